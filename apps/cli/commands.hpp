// The nlgeo subcommands. Each registers its options on the CLI and returns the code to run.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace nlgeo::app {

/// A subcommand's body; returns the process exit code. Throws nlgeo::Error on bad input.
using Command = std::function<int()>;

Command register_check(CLI::App& app);
Command register_sdf(CLI::App& app);
Command register_bench(CLI::App& app);
Command register_verify(CLI::App& app);
Command register_solve(CLI::App& app);

}  // namespace nlgeo::app
