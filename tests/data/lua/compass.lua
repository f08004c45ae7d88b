-- Reads the test device `compass` (`robot.compass.value`, the heading in rad) and turns on
-- the spot until it faces `robot.params.heading` (rad, 1 unless set), then stands: where the
-- robots end up facing tells whether the reading is the robot's heading. Each step leaves the
-- reading in `robot.state`'s tenths, so that the digest follows it.
local target

local function wrapped(a)
  while a > math.pi do a = a - 2 * math.pi end
  while a < -math.pi do a = a + 2 * math.pi end
  return a
end

function init()
  target = tonumber(robot.params.heading or "1")
  robot.in_chain = 0
end

function step()
  local off = wrapped(target - robot.compass.value)
  if math.abs(off) < 0.05 then
    robot.wheels.set_velocity(0, 0)
  elseif off > 0 then
    robot.wheels.set_velocity(-2, 2)
  else
    robot.wheels.set_velocity(2, -2)
  end
  robot.state = math.floor((robot.compass.value + math.pi) * 10)
end
