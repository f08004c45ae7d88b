-- Drives in a circle whose direction says which group the robot is in: the robots an ARGoS
-- file places by hand run it beside avoid.lua's, and robot.params.turn (a second
-- <lua_controller>'s parameter) gives the turn.
function init()
  turn = tonumber(robot.params.turn or "2")
end

function step()
  local front = math.max(robot.proximity[1].value, robot.proximity[24].value)
  if front > 0.3 then
    robot.wheels.set_velocity(-5, 5)
  else
    robot.wheels.set_velocity(6 + turn, 6 - turn)
  end
end
