// Policy files: <name>.safetensors (8-byte little-endian header length, JSON header, raw
// little-endian float32 tensors named agents.<a>.<LibTorch parameter name>) plus <name>.json,
// the manifest (name, version, sha256 of the safetensors file, architecture, action encoding,
// observation layout, agents and which drives which UAV, scenario, recipe, test vectors).
// The loader refuses any file that is malformed or whose test vectors the engine does not
// reproduce, with a specific message.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "hetuav/policy/actor.hpp"

namespace hetuav::api {

class PolicyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Policy {
  std::string name, version, sha256, scenario;
  ActorConfig config;
  std::vector<double> speed_levels_mps;
  /// The observation layout its actors read (velocities scaled by the top speed level).
  TokenLayout layout;
  /// Coupled policies (the ISAC/MASAC baselines) also pick each UAV's precoding: the head has
  /// movements x codebook actions, index movement * codebook + entry, the entries those of
  /// hetuav/codebook.hpp. 0: movement actions only.
  int codebook = 0;
  std::vector<int> uav_agent;  ///< which agent drives UAV k (one entry per trained UAV)
  nlohmann::json manifest;     ///< as loaded, minus the test vectors
  std::vector<std::shared_ptr<const ActorWeights>> agents;  ///< one actor per agent
  /// Agent for UAV k of a request with `uavs` UAVs; throws std::invalid_argument when the
  /// policy has several agents and the count differs from the one it was trained for.
  int agent_for(int k, int uavs) const;
};

/// Loads <dir>/<name>.safetensors + <dir>/<name>.json and checks the test vectors.
Policy load_policy(const std::filesystem::path& manifest_path);

/// What a trainer exports: the manifest fields, one actor per agent, and test vectors (tokens ->
/// the trainer's logits) that the loader will check against the Eigen engine.
struct PolicyExport {
  std::string name, version, scenario;
  std::vector<double> speed_levels_mps;
  int codebook = 0;                                  ///< as Policy::codebook
  TokenVersion observation = TokenVersion::kV1;      ///< the layout the actors read
  std::vector<int> uav_agent;                        ///< which agent drives UAV k
  std::vector<ActorWeights> agents;                  ///< all with the same config
  nlohmann::json recipe = nlohmann::json::object();  ///< how it was made (free form)
  struct TestVector {
    int agent = 0;
    TokenMatrix tokens;
    std::vector<float> logits;
  };
  std::vector<TestVector> test_vectors;
};

/// Writes <dir>/<name>.safetensors and <dir>/<name>.json (each to a temporary file renamed into
/// place, so a reload never sees half a file) and returns the manifest path. Throws PolicyError
/// on an inconsistent export or an I/O failure.
std::filesystem::path write_policy(const std::filesystem::path& dir, const PolicyExport& p);

/// Lower-case hex SHA-256 of a byte string.
std::string sha256_hex(std::string_view bytes);

/// Every policy of a directory, by name; each with its own inference engines.
class PolicyRegistry {
 public:
  /// Loads every *.json manifest in `dir`. A file that fails is skipped and its error kept.
  static PolicyRegistry load_dir(const std::filesystem::path& dir);
  const Policy* find(const std::string& name) const;
  std::vector<std::string> names() const;
  const std::map<std::string, std::string>& errors() const { return errors_; }
  void add(Policy p);

 private:
  std::map<std::string, std::shared_ptr<const Policy>> policies_;
  std::map<std::string, std::string> errors_;
};

}  // namespace hetuav::api
