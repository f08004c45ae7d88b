-- State of every kind a snapshot must carry: shared and cyclic tables, metatables, integers
-- and floats, strings with any bytes, closures over changed locals, a required module, a
-- dofile'd helper and both generators.
local helper = require("lib.helper")
dofile("lib/vec.lua")

STATES = {A = {code = 1}, B = {code = 2}}
local calls = 0
local function bump() calls = calls + 1; return calls end
history = {}

function init()
  robot.state = STATES.A
  counter = 0
  ratio = 0.5
  bytes = "a\0b\255"
  ring = {}
  ring.next = {prev = ring}
  v = Vec.new(1, 2)
  math.randomseed(42)
end

function step()
  counter = counter + 1
  ratio = ratio * 1.5
  local n = bump()
  v = v + Vec.new(robot.random.uniform(), math.random())
  if robot.random.bernoulli(0.3) then
    robot.state = (robot.state == STATES.A) and STATES.B or STATES.A
  end
  history[#history + 1] = helper.scale(counter, robot.random.gaussian(1))
  if #history > 5 then table.remove(history, 1) end
  local sum = 0
  for _, h in ipairs(history) do sum = sum + h end
  robot.wheels.set_velocity(v.x % 10, sum % 10 + n % 3 + (ring.next.prev == ring and 1 or 0))
  robot.range_and_bearing.set_data(1, counter % 256)
  robot.range_and_bearing.set_data(2, robot.state.code)
  robot.range_and_bearing.set_data(3, math.type(counter) == "integer" and 1 or 0)
  robot.range_and_bearing.set_data(4, #bytes)
  robot.range_and_bearing.set_data(5, helper.count())
  robot.in_chain = counter % 2
end
