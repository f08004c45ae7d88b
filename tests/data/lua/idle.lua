-- Does nothing: for tests of what the engine gives every script before its first step.
function init() end

function step() end
