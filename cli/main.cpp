// veneer: the command-line entry point. Each subcommand lives in its own file.
#include <cstdio>
#include <cstring>
#include <string>

#include "cli/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

const Command kCommands[] = {
    {"inspect", veneer::cli::run_inspect, "inspect FILE [--json]: counts, seams, materials, bounds"},
    {"convert", veneer::cli::run_convert, "convert IN OUT [--draco]: rewrite as .glb, .gltf or .obj"},
    {"simplify", veneer::cli::run_simplify, "simplify IN OUT (--faces N | --ratio R) [--paper]: texture-preserving decimation"},
    {"report", veneer::cli::run_report, "report IN --out DIR: level table, contact sheet and RMS plot of the progressive record"},
    {"eval", veneer::cli::run_eval, "eval REFERENCE CANDIDATE: render both and score RMS luminance"},
    {"build", veneer::cli::run_build, "build IN... --store DIR [-j N]: precompute store models from files, folders or @lists"},
    {"serve", veneer::cli::run_serve, "serve --store DIR [--port 8080]: the HTTP LoD service"},
};

void usage(FILE* out) {
  std::fprintf(out,
               "veneer: progressive level-of-detail server for textured furniture models\n\n"
               "usage: veneer COMMAND [ARGS]\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-9s %s\n", c.name, c.summary);
  std::fprintf(out, "\nRun 'veneer COMMAND --help' for a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    usage(stdout);
    return 0;
  }
  if (cmd == "--version") {
    std::printf("veneer 0.1.0\n");
    return 0;
  }
  for (const Command& c : kCommands)
    if (cmd == c.name) return c.run(argc - 1, argv + 1);
  std::fprintf(stderr, "veneer: unknown command '%s'\n\n", cmd.c_str());
  usage(stderr);
  return 2;
}
