// Where the test inputs are.
#pragma once

#include <string>
#include <sys/stat.h>

namespace veneer::test {

inline std::string data_dir() { return VENEER_TEST_DATA_DIR; }
inline std::string shared_dir() { return VENEER_SHARED_MODELS_DIR; }
inline std::string output_dir() { return VENEER_TEST_OUTPUT_DIR; }
inline bool exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0;
}

// Every loadable shared model file (all variants), relative to shared_dir().
inline const char* const kSharedModels[] = {
    "GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb",
    "GlamVelvetSofa/glTF/GlamVelvetSofa.gltf",
    "SheenChair/glTF/SheenChair.gltf",
    "WickerChair/glTF-Binary/WickerChair.glb",
    "WickerChair/glTF/WickerChair.gltf",
    "sofa_03/sofa_03_1k.gltf",
    "wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf",
    "painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf",
    "painted_wooden_stool/painted_wooden_stool_1k.gltf",
    "spot/spot_quadrangulated.obj",
    "spot/spot_triangulated.obj",
    "Duck/glTF-Binary/Duck.glb",
    "Duck/glTF-Draco/Duck.gltf",
    "Duck/glTF-Quantized/Duck.gltf",
    "Duck/glTF/Duck.gltf",
    "DamagedHelmet/glTF/DamagedHelmet.gltf",
    "ToyCar/glTF/ToyCar.gltf",
    "SheenCloth/glTF/SheenCloth.gltf",
};

}  // namespace veneer::test
