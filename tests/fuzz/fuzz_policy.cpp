// libFuzzer target for the policy-file loader: the input is split into a manifest and a
// safetensors file (4-byte little-endian manifest length, manifest, weights), written to a
// private directory and loaded. It must load or throw PolicyError, nothing else.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "hetuav/api/policy_file.hpp"

namespace {

const std::filesystem::path& dir() {
  static const std::filesystem::path d = [] {
    auto p = std::filesystem::temp_directory_path() /
             ("hetuav-fuzz-policy-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  std::uint32_t n = 0;
  std::memcpy(&n, data, 4);
  const std::size_t mlen = std::min<std::size_t>(n, size - 4);
  {
    std::ofstream m(dir() / "p.json", std::ios::binary | std::ios::trunc);
    m.write(reinterpret_cast<const char*>(data + 4), static_cast<std::streamsize>(mlen));
    std::ofstream w(dir() / "p.safetensors", std::ios::binary | std::ios::trunc);
    w.write(reinterpret_cast<const char*>(data + 4 + mlen),
            static_cast<std::streamsize>(size - 4 - mlen));
  }
  try {
    (void)hetuav::api::load_policy(dir() / "p.json");
  } catch (const hetuav::api::PolicyError&) {
  }
  return 0;
}
