-- Aggregation loop functions: paint the black square the robots gather on, count the robots
-- on it each tick (robot.on_spot, declared in the file's reads), and end the run once all are.
-- Each tick's row also samples one robot at random (math.random, the loop functions' own
-- stream of the run seed) and notes its distance from the spot's centre.
local HALF = 0.35
local first_all

local function on_spot()
  local n = 0
  for _, r in ipairs(loop.robots) do n = n + r.vars.on_spot end
  return n
end

function init()
  floor.set_background(1.0)
  floor.paint(-HALF, -HALF, HALF, HALF, 0.0)
end

function post_step()
  local n = on_spot()
  local sampled = loop.robots[math.random(#loop.robots)].pose
  output.row{on_spot = n, sampled_distance = math.sqrt(sampled.x ^ 2 + sampled.y ^ 2)}
  if n == #loop.robots and not first_all then first_all = loop.tick end
end

function is_experiment_finished()
  return first_all ~= nil
end

function destroy()
  output.metric("on_spot", on_spot())
  output.metric("all_on_spot_tick", first_all or -1)
end
