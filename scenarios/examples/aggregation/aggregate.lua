-- Aggregation: wander (turning away from obstacles) until the four motor ground sensors all
-- read black, then stay. robot.on_spot (1 once there) is what the loop functions read.
function init()
  speed = tonumber(robot.params.speed or "10")
  robot.on_spot = 0
end

function step()
  local dark = 0
  for i = 1, #robot.motor_ground do
    if robot.motor_ground[i].value < 0.5 then dark = dark + 1 end
  end
  if dark == #robot.motor_ground then
    robot.on_spot = 1
    robot.wheels.set_velocity(0, 0)
    return
  end
  robot.on_spot = 0
  local x, y = 0, 0
  for i = 1, #robot.proximity do
    local p = robot.proximity[i]
    x, y = x + p.value * math.cos(p.angle), y + p.value * math.sin(p.angle)
  end
  if x > 0.2 then
    if y > 0 then robot.wheels.set_velocity(speed, -speed) else robot.wheels.set_velocity(-speed, speed) end
  else
    local wobble = robot.random.uniform(-4, 4)
    robot.wheels.set_velocity(speed + wobble, speed - wobble)
  end
end

function reset() end

function destroy() end
