-- `robot.params.what` picks state a snapshot cannot hold.
jobs = {}

function init()
  if robot.params.what == "closure" then
    local n = 0
    jobs.tick = function() n = n + 1 end
  end
end

function step()
  if robot.params.what == "coroutine" then
    jobs.worker = coroutine.create(function() coroutine.yield() end)
  end
end
