-- Reads the foot-bot light sensor (`robot.light[1..24]`, each `{angle, value}`, ARGoS's
-- footbot_light) and turns on the spot towards the light it receives, then stands: the
-- direction is the sum of the sensors' directions weighted by their values. A robot that
-- receives nothing stands. Each step leaves the number of the brightest sensor (0: none) in
-- `robot.state`, so that the digest follows the readings.
local atan2 = math.atan2 or math.atan

function init()
  robot.in_chain = 0
end

function step()
  local x, y, best, brightest = 0, 0, 0, 0
  for i = 1, #robot.light do
    local s = robot.light[i]
    x = x + s.value * math.cos(s.angle)
    y = y + s.value * math.sin(s.angle)
    if s.value > best then
      best, brightest = s.value, i
    end
  end
  robot.state = brightest
  local off = atan2(y, x)
  if best == 0 or math.abs(off) < 0.03 then
    robot.wheels.set_velocity(0, 0)
  elseif off > 0 then
    robot.wheels.set_velocity(-2, 2)
  else
    robot.wheels.set_velocity(2, -2)
  end
end
