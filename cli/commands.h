// The veneer subcommands. Each takes its own arguments (argv[0] is the subcommand name) and
// returns the process exit code: 0 success, 1 failure of the work, 2 bad usage.
#pragma once

namespace veneer::cli {

int run_inspect(int argc, char** argv);
int run_convert(int argc, char** argv);
int run_eval(int argc, char** argv);
int run_simplify(int argc, char** argv);
int run_report(int argc, char** argv);
int run_serve(int argc, char** argv);
int run_build(int argc, char** argv);

}  // namespace veneer::cli
