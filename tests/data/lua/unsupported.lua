-- `robot.params.what` picks state a snapshot cannot hold; `robot.params.victim`, when given,
-- is the one robot that holds it.
jobs = {}

local function chosen()
  local victim = robot.params.victim
  return victim == nil or tonumber(robot.id:match("%d+$")) == tonumber(victim)
end

function init()
  if robot.params.what == "closure" then
    local n = 0
    jobs.tick = function() n = n + 1 end
  end
end

function step()
  if robot.params.what == "coroutine" and chosen() then
    jobs.worker = coroutine.create(function() coroutine.yield() end)
  end
end
