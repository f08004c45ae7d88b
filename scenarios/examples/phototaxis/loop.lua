-- Phototaxis loop functions: every tick the robots' mean distance to the light (a row), and
-- at the end that distance, the start's, and how many robots came within 0.5 m.
local LIGHT = {x = 1.5, y = 1.5}
local start

local function distances()
  local sum, near = 0, 0
  for _, r in ipairs(loop.robots) do
    local d = math.sqrt((r.pose.x - LIGHT.x) ^ 2 + (r.pose.y - LIGHT.y) ^ 2)
    sum = sum + d
    if d < 0.5 then near = near + 1 end
  end
  return sum / #loop.robots, near
end

function init()
  start = distances()
end

function post_step()
  local mean, near = distances()
  output.row{mean_distance = mean, near = near}
end

function destroy()
  local mean, near = distances()
  output.metric("start_distance", start)
  output.metric("mean_distance", mean)
  output.metric("near_light", near)
end
