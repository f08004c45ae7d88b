-- Touches every field and function of the foot-bot Lua API that the engine provides; the
-- test reads the global `seen` after each step.
seen = {}

function init()
  seen.id = robot.id
  seen.id_type = type(robot.id)
  seen.params_gain = robot.params.gain
  seen.params_script = robot.params.script
  seen.n_proximity = #robot.proximity
  seen.n_ground = #robot.motor_ground
  seen.offset1 = {robot.motor_ground[1].offset.x, robot.motor_ground[1].offset.y}
  seen.offset3 = {robot.motor_ground[3].offset.x, robot.motor_ground[3].offset.y}
  seen.prox1_angle = robot.proximity[1].angle
  seen.prox24_angle = robot.proximity[24].angle
  robot.distance_scanner.enable()
  robot.distance_scanner.set_rpm(2 * math.pi)
  robot.range_and_bearing.set_data({1, 2, 3, 4, 5, 6, 7, 8, 9, 10})
  robot.leds.set_all_colors("red")
  robot.leds.set_single_color(13, 0, 0, 255)
  robot.leds.set_single_color(2, "1,2,3,4")
  robot.in_chain = 0
  log("init ", robot.id, " ", true, " ", 1.5)
  logerr("init error channel")
  print("print goes to the log")
end

function step()
  seen.prox = {}
  for i = 1, #robot.proximity do
    seen.prox[i] = {robot.proximity[i].value, robot.proximity[i].angle}
  end
  seen.ground = {}
  for i = 1, #robot.motor_ground do seen.ground[i] = robot.motor_ground[i].value end
  seen.short = {}
  for i = 1, #robot.distance_scanner.short_range do
    local r = robot.distance_scanner.short_range[i]
    seen.short[i] = {r.angle, r.distance}
  end
  seen.long = {}
  for i = 1, #robot.distance_scanner.long_range do
    local r = robot.distance_scanner.long_range[i]
    seen.long[i] = {r.angle, r.distance}
  end
  seen.rab = {}
  for i = 1, #robot.range_and_bearing do
    local m = robot.range_and_bearing[i]
    seen.rab[i] = {m.range, m.horizontal_bearing, m.vertical_bearing, #m.data, m.data[1], m.data[10],
                   math.type(m.data[1])}
  end
  seen.random = {
    u0 = robot.random.uniform(), u1 = robot.random.uniform(5), u2 = robot.random.uniform(-2, -1),
    i1 = robot.random.uniform_int(4), i2 = robot.random.uniform_int(10, 12),
    b0 = robot.random.bernoulli(), b1 = robot.random.bernoulli(1), bz = robot.random.bernoulli(0),
    g1 = robot.random.gaussian(1), g2 = robot.random.gaussian(0.5, 100),
    e = robot.random.exponential(2), p = robot.random.poisson(3),
    m0 = math.random(), m1 = math.random(6), m2 = math.random(-3, 3),
  }
  seen.compat = {
    pow = math.pow(2, 10), ldexp = math.ldexp(0.75, 4), frexp = {math.frexp(48)},
    cosh = math.cosh(0), sinh = math.sinh(0), tanh = math.tanh(0), log10 = math.log10(1000),
    atan2 = math.atan2(1, 1),
    band = bit32.band(0xFF, 0x0F), bor = bit32.bor(1, 2, 4), bxor = bit32.bxor(3, 1),
    bnot = bit32.bnot(0), lshift = bit32.lshift(1, 31), rshift = bit32.rshift(0x80000000, 31),
    arshift = bit32.arshift(0x80000000, 4), lrotate = bit32.lrotate(0x80000001, 1),
    extract = bit32.extract(0xF0, 4, 4), replace = bit32.replace(0, 5, 8, 4),
    btest = bit32.btest(2, 3),
    clock = os.clock(), time = os.time(),
  }
  if robot.range_and_bearing[1] then
    robot.range_and_bearing.set_data(1, robot.range_and_bearing[1].data[1] + 256)
  else
    robot.range_and_bearing.clear_data()
  end
  robot.range_and_bearing.set_data(2, 77.9)
  robot.wheels.set_velocity(robot.proximity[1].value * 10, -3.5)
  if robot.motor_ground[1].value == 0 then
    robot.distance_scanner.set_angle(math.pi / 2)
    robot.distance_scanner.disable()
  end
  robot.state = 7
  robot.in_chain = robot.motor_ground[1].value == 0 and 1 or 0
end

function reset()
  seen.reset = (seen.reset or 0) + 1
end

function destroy()
  seen.destroyed = true
end
