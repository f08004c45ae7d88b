//! `robot-agent-luajit`: the `robot-agent` program (`src/main.rs`) built with the `luajit`
//! feature, so that its Lua controllers run on LuaJIT; the launcher starts it for
//! `--lua-engine luajit` (the engine is the program's: no flag or setting chooses it).

#[path = "../main.rs"]
mod robot_agent_main;

fn main() -> std::process::ExitCode {
    robot_agent_main::main()
}
