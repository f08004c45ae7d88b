-- Drives straight until something is close in front, then stops for good and counts itself
-- in the chain.
stopped = false

function init()
  robot.distance_scanner.enable()
  robot.distance_scanner.set_angle(0)
end

function step()
  local front = math.max(robot.proximity[1].value, robot.proximity[24].value)
  if front > 0.5 then stopped = true end
  if stopped then
    robot.wheels.set_velocity(0, 0)
    robot.in_chain = 1
  else
    robot.wheels.set_velocity(10, 10)
    robot.in_chain = 0
  end
end
