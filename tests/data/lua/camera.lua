-- LEDs and the colored-blob omnidirectional camera (`robot.leds`,
-- `robot.colored_blob_omnidirectional_camera`, ARGoS's tables): robot fb1 lights its LEDs
-- red and stands; every other robot enables its camera and turns on the spot towards the
-- nearest red blob it sees, then stands. Each step leaves the number of blobs seen in
-- `robot.state`, so that the digest follows the readings.
local camera = robot.colored_blob_omnidirectional_camera

function init()
  robot.in_chain = 0
  if robot.id == "fb1" then
    robot.leds.set_all_colors("red")
  else
    camera.enable()
  end
end

function step()
  local nearest = nil
  for i = 1, #camera do
    local b = camera[i]
    if b.color.red == 255 and b.color.green == 0 and b.color.blue == 0
      and (nearest == nil or b.distance < nearest.distance) then
      nearest = b
    end
  end
  robot.state = #camera
  if nearest == nil or math.abs(nearest.angle) < 0.03 then
    robot.wheels.set_velocity(0, 0)
  elseif nearest.angle > 0 then
    robot.wheels.set_velocity(-2, 2)
  else
    robot.wheels.set_velocity(2, -2)
  end
end
