local M = {}
local uses = 0
function M.scale(x, k) uses = uses + 1; return x * k end
function M.count() return uses end
return M
