// libdraco exports its own older tinygltf; our calls must bind to libtinygltf (DEPS.md).
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

TEST(LinkGuard, TinyGltfSymbolsComeFromLibTinyGltfNotLibDraco) {
  Dl_info info{};
  auto fn = &tinygltf::TinyGLTF::LoadBinaryFromMemory;
  void* addr = nullptr;
  static_assert(sizeof(fn) >= sizeof(addr));
  std::memcpy(&addr, &fn, sizeof(addr));
  ASSERT_NE(dladdr(addr, &info), 0);
  ASSERT_NE(info.dli_fname, nullptr);
  EXPECT_NE(std::string(info.dli_fname).find("libtinygltf"), std::string::npos) << info.dli_fname;
}
