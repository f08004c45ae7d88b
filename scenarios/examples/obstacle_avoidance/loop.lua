-- Obstacle avoidance loop functions: the distance the robots travel, the share of robot
-- steps spent avoiding (robot.avoiding, declared in the file's reads), and the closest two
-- robots' centres came.
local last, travelled, avoiding, steps, closest = {}, 0, 0, 0, math.huge

function init()
  for i, r in ipairs(loop.robots) do last[i] = {x = r.pose.x, y = r.pose.y} end
end

function post_step()
  local robots = loop.robots
  for i, r in ipairs(robots) do
    travelled = travelled + math.sqrt((r.pose.x - last[i].x) ^ 2 + (r.pose.y - last[i].y) ^ 2)
    last[i].x, last[i].y = r.pose.x, r.pose.y
    avoiding = avoiding + r.vars.avoiding
    steps = steps + 1
    for j = i + 1, #robots do
      local o = robots[j].pose
      closest = math.min(closest, math.sqrt((r.pose.x - o.x) ^ 2 + (r.pose.y - o.y) ^ 2))
    end
  end
  output.row{travelled = travelled, avoiding = avoiding}
end

function destroy()
  output.metric("travelled", travelled)
  output.metric("avoiding_share", avoiding / steps)
  output.metric("closest", closest)
end
