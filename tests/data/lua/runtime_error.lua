local function deeper(t)
  return t.missing.field
end

function init() end

function step()
  if robot.random.uniform() >= 0 and os.clock() >= 0.3 then
    deeper({})
  end
end
