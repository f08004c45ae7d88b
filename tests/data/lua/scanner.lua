-- The distance scanner's actuator call by call, for the unit tests: what each step leaves
-- is the drive its command carries.
local calls = {
  function(s) s.set_angle(1.5) end,
  function(s) s.set_rpm(30) end,
  function(s) s.enable() end,
  function(s) s.disable() end,
  function(s) s.enable() end,
  function(s) s.set_rpm(0) end,
}
local n = 0

function init() end

function step()
  n = n + 1
  if calls[n] then calls[n](robot.distance_scanner) end
end
