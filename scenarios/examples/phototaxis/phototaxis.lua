-- Phototaxis: turn towards the sum of the light sensor's directions weighted by its readings
-- and drive on; turn away from what the proximity sensor sees ahead.
local atan2 = math.atan2 or math.atan

function init()
  speed = tonumber(robot.params.speed or "10")
end

function step()
  local px, py = 0, 0
  for i = 1, #robot.proximity do
    local p = robot.proximity[i]
    px, py = px + p.value * math.cos(p.angle), py + p.value * math.sin(p.angle)
  end
  if px > 0.3 then
    -- Something ahead: turn away from it.
    if py > 0 then robot.wheels.set_velocity(speed, -speed) else robot.wheels.set_velocity(-speed, speed) end
    return
  end
  local x, y = 0, 0
  for i = 1, #robot.light do
    local s = robot.light[i]
    x, y = x + s.value * math.cos(s.angle), y + s.value * math.sin(s.angle)
  end
  if x == 0 and y == 0 then
    robot.wheels.set_velocity(speed, speed)
    return
  end
  local off = atan2(y, x)
  local turn = math.max(-1, math.min(1, off)) * speed
  robot.wheels.set_velocity(speed - turn, speed + turn)
end

function reset() end

function destroy() end
