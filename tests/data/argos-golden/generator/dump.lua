-- Dumps every reading of the devices named in <params devices="...">, one JSON object per line
-- and per tick, to <params out="DIR">/<robot id>.jsonl, and performs the actions of
-- <params plan="...">. Every number is written with %.17g, so a double survives the trip
-- bit for bit.
--
-- params (all strings, as ARGoS passes them):
--   out      folder for the output (must exist)
--   devices  comma-separated: pose,proximity,light,light_generic,motor_ground,base_ground,
--            scanner,rab,wheels,camera (light_generic: the `light` sensor's plain numbers)
--   dump     tick ranges to dump, comma-separated: "1-3", "0-5,10,20-22" (0 = inside init())
--   plan     actions, ';'-separated "WHEN ACTION ARGS...", WHEN = init, a tick number or
--            every (init and every step); an action at tick t runs inside step() of tick
--            t, after that tick's dump:
--              wheels L R          robot.wheels.set_velocity(L, R)           (cm/s)
--              leds_all COLOUR     robot.leds.set_all_colors(COLOUR)
--              led I COLOUR        robot.leds.set_single_color(I, COLOUR)
--                                  COLOUR = a name ("red") or "R G B"
--              cam on|off          robot.colored_blob_omnidirectional_camera.enable()/disable()
--              rab I V             robot.range_and_bearing.set_data(I, V)
--              rab_all V1 .. Vn    robot.range_and_bearing.set_data({V1, .., Vn})
--              rab_id I            robot.range_and_bearing.set_data(I, number in robot.id)
--              rab_clear           robot.range_and_bearing.clear_data()
--              scan on|off         robot.distance_scanner.enable()/disable()
--              scan_rpm V          robot.distance_scanner.set_rpm(V)
--              scan_angle V        robot.distance_scanner.set_angle(V)

local out_file = nil
local devices = {}
local dump_ranges = {}
local plan = {}
local tick = 0

local function num(x)
   if x ~= x then return '"nan"' end
   if x == math.huge then return '"inf"' end
   if x == -math.huge then return '"-inf"' end
   return string.format("%.17g", x)
end

local function str(s)
   return '"' .. string.gsub(tostring(s), '["\\]', '\\%0') .. '"'
end

local function split(s, sep)
   local parts = {}
   for piece in string.gmatch(s, "([^" .. sep .. "]+)") do
      piece = string.match(piece, "^%s*(.-)%s*$")
      if piece ~= "" then parts[#parts + 1] = piece end
   end
   return parts
end

local function array(t, item)
   local parts = {}
   for i = 1, #t do parts[i] = item(t[i]) end
   return "[" .. table.concat(parts, ",") .. "]"
end

local function value_angle(r)
   return '{"value":' .. num(r.value) .. ',"angle":' .. num(r.angle) .. '}'
end

local function value_offset(r)
   return '{"value":' .. num(r.value) .. ',"offset":[' .. num(r.offset.x) .. ',' ..
      num(r.offset.y) .. ']}'
end

local function angle_distance(r)
   return '{"angle":' .. num(r.angle) .. ',"distance":' .. num(r.distance) .. '}'
end

local function rab_packet(p)
   return '{"data":' .. array(p.data, num) .. ',"range":' .. num(p.range) ..
      ',"horizontal_bearing":' .. num(p.horizontal_bearing) ..
      ',"vertical_bearing":' .. num(p.vertical_bearing) .. '}'
end

local function blob(b)
   return '{"distance":' .. num(b.distance) .. ',"angle":' .. num(b.angle) ..
      ',"color":[' .. num(b.color.red) .. ',' .. num(b.color.green) .. ',' ..
      num(b.color.blue) .. ']}'
end

local dumpers = {
   pose = function()
      local p = robot.positioning.position
      local q = robot.positioning.orientation
      local z, y, x = q:toeulerangles()
      return '{"position":[' .. num(p.x) .. ',' .. num(p.y) .. ',' .. num(p.z) ..
         '],"orientation":[' .. num(q.w) .. ',' .. num(q.x) .. ',' .. num(q.y) .. ',' ..
         num(q.z) .. '],"euler_zyx":[' .. num(z) .. ',' .. num(y) .. ',' .. num(x) .. ']}'
   end,
   proximity = function() return array(robot.proximity, value_angle) end,
   light = function() return array(robot.light, value_angle) end,
   light_generic = function() return array(robot.light, num) end,
   motor_ground = function() return array(robot.motor_ground, value_offset) end,
   base_ground = function() return array(robot.base_ground, value_offset) end,
   scanner = function()
      return '{"short_range":' .. array(robot.distance_scanner.short_range, angle_distance) ..
         ',"long_range":' .. array(robot.distance_scanner.long_range, angle_distance) .. '}'
   end,
   rab = function() return array(robot.range_and_bearing, rab_packet) end,
   wheels = function()
      local w = robot.wheels
      return '{"distance_left":' .. num(w.distance_left) .. ',"distance_right":' ..
         num(w.distance_right) .. ',"velocity_left":' .. num(w.velocity_left) ..
         ',"velocity_right":' .. num(w.velocity_right) .. ',"axis_length":' ..
         num(w.axis_length) .. '}'
   end,
   camera = function() return array(robot.colored_blob_omnidirectional_camera, blob) end,
}

local function wanted(t)
   for _, r in ipairs(dump_ranges) do
      if t >= r[1] and t <= r[2] then return true end
   end
   return false
end

local function dump()
   if not wanted(tick) then return end
   local parts = { '{"tick":' .. num(tick) .. ',"id":' .. str(robot.id) }
   for _, name in ipairs(devices) do
      parts[#parts + 1] = str(name) .. ":" .. dumpers[name]()
   end
   out_file:write(table.concat(parts, ","), "}\n")
   out_file:flush()
end

local function colour_args(args, first)
   if #args == first then return { args[first] } end
   return { tonumber(args[first]), tonumber(args[first + 1]), tonumber(args[first + 2]) }
end

local actions = {
   wheels = function(a) robot.wheels.set_velocity(tonumber(a[2]), tonumber(a[3])) end,
   leds_all = function(a) robot.leds.set_all_colors(table.unpack(colour_args(a, 2))) end,
   led = function(a) robot.leds.set_single_color(tonumber(a[2]), table.unpack(colour_args(a, 3))) end,
   cam = function(a)
      if a[2] == "on" then robot.colored_blob_omnidirectional_camera.enable()
      else robot.colored_blob_omnidirectional_camera.disable() end
   end,
   rab = function(a) robot.range_and_bearing.set_data(tonumber(a[2]), tonumber(a[3])) end,
   rab_all = function(a)
      local bytes = {}
      for i = 2, #a do bytes[#bytes + 1] = tonumber(a[i]) end
      robot.range_and_bearing.set_data(bytes)
   end,
   rab_id = function(a)
      robot.range_and_bearing.set_data(tonumber(a[2]), tonumber(string.match(robot.id, "%d+")))
   end,
   rab_clear = function() robot.range_and_bearing.clear_data() end,
   scan = function(a)
      if a[2] == "on" then robot.distance_scanner.enable() else robot.distance_scanner.disable() end
   end,
   scan_rpm = function(a) robot.distance_scanner.set_rpm(tonumber(a[2])) end,
   scan_angle = function(a) robot.distance_scanner.set_angle(tonumber(a[2])) end,
}

local function act(when)
   for _, a in ipairs(plan[when] or {}) do
      local f = actions[a[1]]
      if f == nil then error("unknown plan action '" .. a[1] .. "'") end
      f(a)
   end
end

function init()
   local p = robot.params
   out_file = assert(io.open(p.out .. "/" .. robot.id .. ".jsonl", "w"))
   devices = split(p.devices or "", ",")
   for _, name in ipairs(devices) do
      if dumpers[name] == nil then error("unknown device '" .. name .. "'") end
   end
   for _, r in ipairs(split(p.dump or "", ",")) do
      local a, b = string.match(r, "^(%d+)-(%d+)$")
      if a == nil then a = string.match(r, "^(%d+)$"); b = a end
      if a == nil then error("bad dump range '" .. r .. "'") end
      dump_ranges[#dump_ranges + 1] = { tonumber(a), tonumber(b) }
   end
   for _, item in ipairs(split(p.plan or "", ";")) do
      local words = split(item, " ")
      local when = (words[1] == "init" or words[1] == "every") and words[1] or tonumber(words[1])
      if when == nil then error("bad plan item '" .. item .. "'") end
      table.remove(words, 1)
      plan[when] = plan[when] or {}
      table.insert(plan[when], words)
   end
   tick = 0
   dump()
   act("init")
   act("every")
end

function step()
   tick = tick + 1
   dump()
   act(tick)
   act("every")
end

function reset() end

function destroy()
   if out_file then out_file:close() end
end
