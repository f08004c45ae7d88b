-- What the sandbox leaves out and what it changes; the test reads `seen`.
function init()
  local ok_dump, dumped = pcall(string.dump, function() end)
  local binary, binary_err = load(dumped)
  seen = {
    io = io == nil, execute = os.execute == nil, getenv = os.getenv == nil,
    debug_getinfo = debug.getinfo == nil, traceback = type(debug.traceback("x")),
    loadstring = loadstring == nil, unpack = unpack == nil,
    binary_refused = binary == nil and ok_dump, binary_err = binary_err,
    text = load("return 1 + 1")(),
    cpath = package.cpath, loadlib = package.loadlib == nil,
    version = _VERSION,
    ipairs_meta = 0,
    missing_dofile = select(2, pcall(dofile, "no/such/file.lua")),
  }
  local proxy = setmetatable({}, {__ipairs = function(t)
    return function(_, i) if i < 3 then return i + 1, i + 1 end end, t, 0
  end})
  for _, v in ipairs(proxy) do seen.ipairs_meta = seen.ipairs_meta + v end
end

function step() end
