function init()
end

function step()
  local x = = 1
end
