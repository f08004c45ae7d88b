-- Drives straight at 10 cm/s, slowing to 5 cm/s while its front proximity sensors see
-- something, so that what it pushes changes what it does.
function init() robot.wheels.set_velocity(10, 10) end

function step()
  local front = math.max(robot.proximity[1].value, robot.proximity[24].value)
  if front > 0.5 then
    robot.wheels.set_velocity(5, 5)
  else
    robot.wheels.set_velocity(10, 10)
  end
end
