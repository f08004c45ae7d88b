-- `robot.params.how` picks the loop: plain, inside pcall, inside a coroutine, or one that
-- fills memory.
function init() end

function step()
  local how = robot.params.how
  if how == "plain" then
    while true do end
  elseif how == "pcall" then
    while true do pcall(function() while true do end end) end
  elseif how == "coroutine" then
    local co = coroutine.create(function() while true do end end)
    while true do coroutine.resume(co) end
  elseif how == "memory" then
    local t = {}
    while true do t[#t + 1] = string.rep("x", 1000000) .. #t end
  end
end
