-- Fails every robot whose `robot.id` does not carry the id prefix of tests/data/argos's
-- foot-bots (`bot`), for `launch run --argos FILE --lua SCRIPT`.
function init() end

function step()
  assert(robot.id:match("^bot%d+$"), "robot.id is " .. robot.id)
  robot.wheels.set_velocity(5, 5)
end
