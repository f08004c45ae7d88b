-- Obstacle avoidance for the ARGoS-file tests: straight ahead until the proximity sensor
-- sees something in front, then a turn away from the strongest reading; a random wobble from
-- robot.random keeps the robots from repeating each other. robot.params.speed sets the pace.
function init()
  speed = tonumber(robot.params.speed or "8")
end

function step()
  local best, at = 0, 1
  for i = 1, #robot.proximity do
    if robot.proximity[i].value > best then
      best, at = robot.proximity[i].value, i
    end
  end
  if best > 0.1 and (at <= 6 or at >= 19) then
    if at <= 6 then
      robot.wheels.set_velocity(speed, -speed)
    else
      robot.wheels.set_velocity(-speed, speed)
    end
  else
    local wobble = robot.random.uniform(-1, 1)
    robot.wheels.set_velocity(speed + wobble, speed - wobble)
  end
end

function reset() end

function destroy() end
