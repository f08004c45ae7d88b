-- Drives straight until the floor turns black under its front ground sensors (the motor
-- ground sensors 1 and 4, or the base ground sensor 1 in front), then stops for good.
stopped = false

function init() end

function step()
  local front = math.min(robot.motor_ground[1].value, robot.motor_ground[4].value)
  if front < 0.5 or robot.base_ground[1].value == 0 then stopped = true end
  if stopped then
    robot.wheels.set_velocity(0, 0)
  else
    robot.wheels.set_velocity(20, 20)
  end
end
