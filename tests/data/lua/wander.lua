-- A random walk with obstacle avoidance for the end-to-end tests: every sensor steers it, so
-- the run's digest follows every reading; it uses both generators, the scanner (each robot
-- driving its own), messages, LEDs, parameters, a dofile'd class and the chain flag, and keeps
-- state in globals and upvalues for snapshots, and in the string metatable (set in `init`, so
-- that only a snapshot restores it). `robot.params.fail` makes robot `victim` fail at step
-- `at`: `error` (a runtime error three calls deep), `loop` (an endless loop), `find` (a
-- `string.find` that runs for hours in C, out of the instruction budget's reach) or `fill`
-- (tables until the memory limit).
dofile("lib/vec.lua")

local turns = 0
heard = {}

local function pick_turn()
  turns = turns + 1
  if robot.random.bernoulli(0.5) then return 1 else return -1 end
end

local function deeper(t)
  return t.missing.field
end

local function fail_here()
  return deeper({})
end

local function times(s, n)
  return #s * n
end

function init()
  me = tonumber((string.gsub(robot.id, "%a+", "")))
  speed = tonumber(robot.params.speed or "10")
  steps = 0
  turning = 0
  math.randomseed(me)
  robot.distance_scanner.enable()
  robot.distance_scanner.set_rpm(2 * math.pi)
  robot.leds.set_all_colors("green")
  robot.in_chain = 0
  getmetatable("").__call = times
end

function step()
  steps = steps + 1
  if robot.params.fail and tonumber(robot.params.victim) == me
      and steps == tonumber(robot.params.at) then
    if robot.params.fail == "error" then
      fail_here()
    elseif robot.params.fail == "loop" then
      while true do end
    elseif robot.params.fail == "find" then
      log("robot ", me, " enters string.find")
      string.find(string.rep("a", 100000), ".-.-.-.-.-.-.-b")
    elseif robot.params.fail == "fill" then
      local t = {}
      while true do t[#t + 1] = {} end
    end
  end
  -- A call through the string metatable: an error unless a respawn restored it.
  local _ = ("ab")(2)
  local push = Vec.new(0, 0)
  for i = 1, #robot.proximity do
    local p = robot.proximity[i]
    push = push + Vec.new(-p.value * math.cos(p.angle), -p.value * math.sin(p.angle))
  end
  for i = 1, #robot.distance_scanner.short_range do
    local r = robot.distance_scanner.short_range[i]
    if r.distance > 0 and r.distance < 20 then
      push = push + Vec.new(-math.cos(r.angle) / r.distance, -math.sin(r.angle) / r.distance)
    end
  end
  local dark = 0
  for i = 1, #robot.motor_ground do dark = dark + (1 - robot.motor_ground[i].value) end
  heard = {}
  for i = 1, #robot.range_and_bearing do
    local m = robot.range_and_bearing[i]
    heard[#heard + 1] = {m.range, m.horizontal_bearing, m.data[1]}
  end
  if turning > 0 then
    turning = turning - 1
  elseif math.abs(push.x) + math.abs(push.y) > 0.1 or robot.random.uniform() < 0.02 then
    turning = robot.random.uniform_int(3, 12) * pick_turn()
    turning = math.abs(turning)
    direction = pick_turn()
  end
  if me % 2 == 0 then
    if turning > 0 then
      robot.distance_scanner.set_angle(0)
    else
      robot.distance_scanner.set_rpm(2 * math.pi)
    end
  elseif steps % 40 == 20 then
    robot.distance_scanner.disable()
  elseif steps % 40 == 30 then
    robot.distance_scanner.set_rpm(4 * math.pi)
  end
  local jitter = robot.random.gaussian(0.5) + math.random() - 0.5
  if turning > 0 then
    robot.wheels.set_velocity(direction * speed / 2 + jitter, -direction * speed / 2)
  else
    robot.wheels.set_velocity(speed + jitter, speed - jitter)
  end
  robot.range_and_bearing.set_data({me % 256, #heard, turns % 256, steps % 256, 0, 0, 0, 0, 0,
                                    math.floor(dark * 10) % 256})
  if dark > 2 then
    robot.leds.set_single_color(13, "red")
    robot.in_chain = 1
  else
    robot.in_chain = 0
  end
  robot.state = turning > 0 and 1 or 0
end

function destroy()
  log("robot ", robot.id, " took ", steps, " steps and turned ", turns, " times")
end
