// veneer convert IN OUT [--draco]
#include <cstdio>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/io/export.h"
#include "core/io/import.h"

namespace veneer::cli {

int run_convert(int argc, char** argv) {
  Args args(argc, argv, {"draco", "help"});
  if (args.has("help") || args.positional().size() != 2) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer convert IN OUT [--draco] [--weld-epsilon E] [--texture IMAGE]\n"
                 "  the output format follows OUT's extension: .glb, .gltf (+ .bin and images) or .obj (+ .mtl)\n"
                 "  --draco         compress glTF primitives with KHR_draco_mesh_compression\n"
                 "  --weld-epsilon  also weld positions closer than E (model units)\n"
                 "  --texture       base colour image for an OBJ without MTL\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"draco", "help", "weld-epsilon", "texture"})) {
    std::fprintf(stderr, "veneer convert: unknown option --%s\n", u.c_str());
    return 2;
  }
  if (same_file(args.positional()[0], args.positional()[1])) {
    std::fprintf(stderr, "veneer convert: %s is the input; writing it would lose the original (choose another output)\n",
                 args.positional()[1].c_str());
    return 2;
  }
  core::ImportOptions opt;
  auto eps = args.number("weld-epsilon", 0);
  if (!eps) return 2;
  opt.weld_epsilon = *eps;
  opt.obj_texture = args.get_or("texture", "");
  auto asset = core::import_file(args.positional()[0], opt);
  if (!asset.is_ok()) {
    std::fprintf(stderr, "veneer convert: %s\n", asset.status().message().c_str());
    return 1;
  }
  core::ExportOptions eo;
  eo.draco = args.has("draco");
  const std::string& out = args.positional()[1];
  Status st = core::export_file(*asset, out, eo);
  if (!st.is_ok()) {
    std::fprintf(stderr, "veneer convert: %s: %s\n", out.c_str(), st.message().c_str());
    return 1;
  }
  std::printf("%s: %zu triangles, %zu materials -> %s\n", asset->source.c_str(), asset->mesh.triangle_count(),
              asset->materials.size(), out.c_str());
  return 0;
}

}  // namespace veneer::cli
