-- Obstacle avoidance: straight ahead until the proximity sensor sees something in front,
-- then a turn away from it. robot.avoiding (1 while turning, else 0) is what the loop
-- functions read.
function init()
  speed = tonumber(robot.params.speed or "10")
  robot.avoiding = 0
end

function step()
  local x, y = 0, 0
  for i = 1, #robot.proximity do
    local p = robot.proximity[i]
    x, y = x + p.value * math.cos(p.angle), y + p.value * math.sin(p.angle)
  end
  if x > 0.2 then
    robot.avoiding = 1
    if y > 0 then robot.wheels.set_velocity(speed, -speed) else robot.wheels.set_velocity(-speed, speed) end
  else
    robot.avoiding = 0
    local wobble = robot.random.uniform(-1, 1)
    robot.wheels.set_velocity(speed + wobble, speed - wobble)
  end
end

function reset() end

function destroy() end
