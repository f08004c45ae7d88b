-- Broadcasts its number plus one, and steers towards the first robot it hears, faster the
-- more bytes that robot's message carries (its own data size: ARGoS delivers messages only
-- between robots of one size); a robot that hears no one circles.
function init()
  local number = tonumber(string.match(robot.id, "%d+$")) or 0
  robot.range_and_bearing.set_data(1, number + 1)
end

function step()
  local heard = robot.range_and_bearing
  if #heard == 0 then
    robot.wheels.set_velocity(6, 3)
    return
  end
  local m = heard[1]
  local v = 2 + #m.data
  local turn = 3 * m.horizontal_bearing
  robot.wheels.set_velocity(v - turn, v + turn)
end
