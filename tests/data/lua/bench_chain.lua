-- A chain-forming controller in the style of course controllers, for the engine's bench: a
-- vector class with metatables, every sensor parsed into new tables each tick, a small state
-- machine and a message. Not the study's controller.
local V = {}
V.__index = V
function V.polar(len, a) return setmetatable({x = len * math.cos(a), y = len * math.sin(a)}, V) end
function V.__add(a, b) return setmetatable({x = a.x + b.x, y = a.y + b.y}, V) end
function V:angle() return math.atan(self.y, self.x) end
function V:len() return math.sqrt(self.x * self.x + self.y * self.y) end

EXPLORER, FOLLOWER, BEACON = 7, 5, 2
local me

function init()
  me = tonumber((string.gsub(robot.id, "%a+", "")))
  robot.state = EXPLORER
  robot.in_chain = 0
  steps = 0
  robot.distance_scanner.enable()
  robot.distance_scanner.set_rpm(2 * math.pi)
end

local function neighbours()
  local seen = {beacons = 0, explorers = 0, closest = {range = 1e9}}
  for i = 1, #robot.range_and_bearing do
    local m = robot.range_and_bearing[i]
    local kind = m.data[2]
    if kind == BEACON then
      seen.beacons = seen.beacons + 1
      if m.range < seen.closest.range then
        seen.closest = {range = m.range, bearing = m.horizontal_bearing, id = m.data[1]}
      end
    elseif kind == EXPLORER then
      seen.explorers = seen.explorers + 1
    end
  end
  return seen
end

local function avoidance()
  local sum = V.polar(0, 0)
  for i = 1, #robot.proximity do
    local p = robot.proximity[i]
    sum = sum + V.polar(p.value, p.angle + math.pi)
  end
  for _, list in ipairs({robot.distance_scanner.short_range, robot.distance_scanner.long_range}) do
    for i = 1, #list do
      if list[i].distance > 0 then
        sum = sum + V.polar(1 - (list[i].distance - 4) / 146, list[i].angle + math.pi)
      end
    end
  end
  return sum
end

function step()
  steps = steps + 1
  local n = neighbours()
  local dir = V.polar(1, 0) + avoidance()
  local grey = 0
  for i = 1, 4 do grey = grey + robot.motor_ground[i].value end
  if robot.state == EXPLORER then
    if n.beacons > 0 then robot.state = FOLLOWER
    elseif steps > 100 and grey == 4 and robot.random.uniform() < 0.05 then
      robot.state = BEACON
      robot.in_chain = 1
    end
  elseif robot.state == FOLLOWER then
    if n.beacons == 1 and n.closest.range > 130 then
      robot.state = BEACON
      robot.in_chain = 1
    elseif n.beacons > 0 then
      dir = dir + V.polar(0.5, n.closest.bearing)
    end
  end
  robot.range_and_bearing.set_data({me, robot.state, 0, 0, 0, 0, 0, 0, 0, 0})
  if robot.state == BEACON then
    robot.wheels.set_velocity(0, 0)
  else
    local a = dir:angle()
    local fwd = math.abs(a) <= math.pi / 2 and math.cos(a) or 0
    robot.wheels.set_velocity(10 * fwd - 20 * a * 0.14, 10 * fwd + 20 * a * 0.14)
  end
end
