#include "hetuav/api/policy_file.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "hetuav/precoding/codebook.hpp"

namespace hetuav::api {
namespace {

using nlohmann::json;
constexpr std::uint64_t kMaxHeader = 100u << 20;  // 100 MiB
constexpr float kTestVectorRelTol = 1e-4f;

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw PolicyError("cannot open " + p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string shape_str(const std::vector<int>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

template <class T>
T get(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw PolicyError(where + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw PolicyError(where + ": field '" + key + "' has the wrong type");
  }
}

struct TensorEntry {
  std::vector<int> shape;
  std::uint64_t begin = 0, end = 0;
};

}  // namespace

int Policy::agent_for(int k, int uavs) const {
  if (agents.size() == 1) return 0;
  if (uavs != static_cast<int>(uav_agent.size()))
    throw std::invalid_argument("policy '" + name + "' drives " + std::to_string(uav_agent.size()) +
                                " UAVs with separate actors; the request has " +
                                std::to_string(uavs));
  return uav_agent[static_cast<std::size_t>(k)];
}

namespace {
Policy load_policy_unchecked(const std::filesystem::path& manifest_path);
}  // namespace

// Every failure of a malformed file is a PolicyError: a JSON type mismatch anywhere (found by
// the policy fuzzer: a tensor whose dtype was an array) must not escape as another exception.
Policy load_policy(const std::filesystem::path& manifest_path) {
  try {
    return load_policy_unchecked(manifest_path);
  } catch (const PolicyError&) {
    throw;
  } catch (const json::exception& e) {
    throw PolicyError(manifest_path.filename().string() + ": malformed: " + e.what());
  } catch (const std::length_error& e) {
    throw PolicyError(manifest_path.filename().string() + ": malformed sizes: " + e.what());
  } catch (const std::bad_alloc&) {
    throw PolicyError(manifest_path.filename().string() + ": sizes too large to allocate");
  }
}

namespace {

// The manifest's observation layout (a file without one is v1, the only layout before v2); its
// velocities are scaled by the action encoding's top speed.
void read_observation(Policy& p, const json& m, const std::string& where) {
  std::string name = "hetuav-tokens-v1";
  if (m.contains("observation")) {
    const json obs = get<json>(m, "observation", where);
    name = get<std::string>(obs, "layout", where + " observation");
    if (obs.contains("features") &&
        get<int>(obs, "features", where + " observation") != p.config.features)
      throw PolicyError(where + ": observation.features differs from architecture.features");
  }
  const auto version = TokenLayout::version_named(name);
  if (!version)
    throw PolicyError(where + ": unknown observation layout '" + name +
                      "' (known: hetuav-tokens-v1, hetuav-tokens-v2)");
  p.layout.version = *version;
  if (p.layout.features() != p.config.features)
    throw PolicyError(where + ": layout " + name + " has " + std::to_string(p.layout.features()) +
                      " features, the architecture " + std::to_string(p.config.features));
  double top = 0.0;
  for (const double v : p.speed_levels_mps) {
    if (!(v >= 0.0) || !std::isfinite(v))
      throw PolicyError(where + ": action_encoding.speed_levels_mps must be finite and >= 0");
    top = std::max(top, v);
  }
  if (top <= 0.0)
    throw PolicyError(where + ": action_encoding.speed_levels_mps needs a positive speed");
  p.layout.speed_scale_mps = top;
}

// The manifest's architecture, action encoding and agents; returns the agent count.
int read_manifest(Policy& p, const json& m, const std::string& where) {
  p.name = get<std::string>(m, "name", where);
  p.version = get<std::string>(m, "version", where);
  p.sha256 = get<std::string>(m, "sha256", where);
  p.scenario =
      m.contains("scenario") && m["scenario"].is_string() ? m["scenario"].get<std::string>() : "";
  const json arch = get<json>(m, "architecture", where);
  p.config.features = get<int>(arch, "features", where + " architecture");
  p.config.d_model = get<int>(arch, "d_model", where + " architecture");
  p.config.heads = get<int>(arch, "heads", where + " architecture");
  p.config.layers = get<int>(arch, "layers", where + " architecture");
  p.config.feedforward = get<int>(arch, "feedforward", where + " architecture");
  p.config.mlp = get<std::vector<int>>(arch, "mlp", where + " architecture");
  p.config.actions = get<int>(arch, "actions", where + " architecture");
  if (arch.value("norm", "post") != "post")
    throw PolicyError(where + ": only post-norm encoder layers are supported");
  try {
    p.config.validate();
  } catch (const std::invalid_argument& e) {
    throw PolicyError(where + ": architecture: " + e.what());
  }
  const json enc = get<json>(m, "action_encoding", where);
  p.speed_levels_mps =
      get<std::vector<double>>(enc, "speed_levels_mps", where + " action_encoding");
  if (enc.contains("precoding_codebook")) {
    const auto names =
        get<std::vector<std::string>>(enc, "precoding_codebook", where + " action_encoding");
    if (static_cast<int>(names.size()) != kCodebookSize)
      throw PolicyError(where + ": action_encoding.precoding_codebook must have the " +
                        std::to_string(kCodebookSize) + " entries of the service's codebook");
    for (int e = 0; e < kCodebookSize; ++e)
      if (names[static_cast<std::size_t>(e)] != codebook_entry_name(e))
        throw PolicyError(where + ": action_encoding.precoding_codebook[" + std::to_string(e) +
                          "] is '" + names[static_cast<std::size_t>(e)] + "', the service's is '" +
                          codebook_entry_name(e) + "'");
    p.codebook = kCodebookSize;
  }
  const int per_move = std::max(p.codebook, 1);
  if (static_cast<int>(p.speed_levels_mps.size()) * 5 * per_move != p.config.actions)
    throw PolicyError(where + ": action_encoding has " + std::to_string(p.speed_levels_mps.size()) +
                      " speed levels x 5 directions" +
                      (p.codebook ? " x " + std::to_string(p.codebook) + " codebook entries" : "") +
                      ", but the head has " + std::to_string(p.config.actions) + " actions");
  read_observation(p, m, where);
  const int n_agents = get<int>(m, "agents", where);
  if (n_agents < 1 || n_agents > 64) throw PolicyError(where + ": agents must be in 1..64");
  p.uav_agent = get<std::vector<int>>(m, "uav_agent", where);
  for (int a : p.uav_agent)
    if (a < 0 || a >= n_agents) throw PolicyError(where + ": uav_agent names an unknown agent");
  return n_agents;
}

// A safetensors file: its bytes and the F32 tensors its header lists, each checked against the
// data section.
struct Safetensors {
  std::string name;   // the file's name, for messages
  std::string bytes;  // the whole file
  const char* data = nullptr;
  std::map<std::string, TensorEntry> entries;
};

Safetensors read_safetensors(const std::filesystem::path& path) {
  Safetensors st;
  st.bytes = read_file(path);
  st.name = path.filename().string();
  const std::string& sw = st.name;
  const std::string& bytes = st.bytes;
  if (bytes.size() < 8)
    throw PolicyError(sw + ": truncated: shorter than the 8-byte header length");
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i)
    n = (n << 8) | static_cast<unsigned char>(bytes[static_cast<std::size_t>(i)]);
  if (n > kMaxHeader || n > bytes.size() - 8)
    throw PolicyError(sw + ": oversized header: header length " + std::to_string(n) +
                      " exceeds the file (" + std::to_string(bytes.size()) + " bytes) or 100 MiB");
  json header;
  try {
    header = json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(n));
  } catch (const json::exception& e) {
    throw PolicyError(sw + ": header is not valid JSON: " + e.what());
  }
  if (!header.is_object()) throw PolicyError(sw + ": header is not a JSON object");
  const std::uint64_t data_size = bytes.size() - 8 - n;
  for (const auto& [name, t] : header.items()) {
    if (name == "__metadata__") continue;
    const std::string dtype = t.is_object() && t.contains("dtype") && t["dtype"].is_string()
                                  ? t["dtype"].get<std::string>()
                                  : "";
    if (dtype != "F32")
      throw PolicyError(sw + ": tensor " + name + " has dtype '" + dtype + "', expected F32");
    TensorEntry e;
    e.shape = get<std::vector<int>>(t, "shape", sw + " tensor " + name);
    const auto off = get<std::vector<std::uint64_t>>(t, "data_offsets", sw + " tensor " + name);
    if (off.size() != 2 || off[1] < off[0])
      throw PolicyError(sw + ": tensor " + name + " has malformed data_offsets");
    e.begin = off[0];
    e.end = off[1];
    if (e.end > data_size)
      throw PolicyError(sw + ": truncated: tensor " + name + " ends at byte " +
                        std::to_string(e.end) + " of a " + std::to_string(data_size) +
                        "-byte data section");
    std::uint64_t count = 1;
    for (int d : e.shape) {
      if (d < 0) throw PolicyError(sw + ": tensor " + name + " has a negative dimension");
      count *= static_cast<std::uint64_t>(d);
    }
    if (count * 4 != e.end - e.begin)
      throw PolicyError(sw + ": tensor " + name + " holds " + std::to_string(e.end - e.begin) +
                        " bytes, shape " + shape_str(e.shape) + " needs " +
                        std::to_string(count * 4));
    st.entries.emplace(name, std::move(e));
  }
  st.data = st.bytes.data() + 8 + n;
  return st;
}

// Every agent's actor weights from the file's tensors.
void load_agents(Policy& p, const Safetensors& st, int n_agents) {
  for (int a = 0; a < n_agents; ++a) {
    ActorWeights w;
    w.config = p.config;
    allocate_actor(w);
    for (const auto& spec : actor_tensor_specs(p.config)) {
      const std::string full = "agents." + std::to_string(a) + "." + spec.name;
      const auto it = st.entries.find(full);
      if (it == st.entries.end()) throw PolicyError(st.name + ": missing tensor " + full);
      if (it->second.shape != spec.shape)
        throw PolicyError(st.name + ": tensor " + full + " has shape " +
                          shape_str(it->second.shape) + ", the architecture needs " +
                          shape_str(spec.shape));
      float* dst = actor_tensor_data(w, spec.name);
      // safetensors data is little-endian; this build targets little-endian machines.
      std::memcpy(dst, st.data + it->second.begin, it->second.end - it->second.begin);
    }
    p.agents.push_back(std::make_shared<const ActorWeights>(std::move(w)));
  }
}

// Test vectors: the engine must reproduce the trainer's logits.
void check_test_vectors(const Policy& p, const json& m, const std::string& where, int n_agents) {
  const json vectors = get<json>(m, "test_vectors", where);
  if (!vectors.is_array() || vectors.empty())
    throw PolicyError(where + ": test_vectors must be a non-empty array");
  std::vector<ActorNetwork> nets;
  for (const auto& w : p.agents) nets.emplace_back(w);
  for (std::size_t v = 0; v < vectors.size(); ++v) {
    const std::string at = where + " test vector " + std::to_string(v);
    const int a = get<int>(vectors[v], "agent", at);
    if (a < 0 || a >= n_agents) throw PolicyError(at + ": unknown agent");
    const auto rows = get<std::vector<std::vector<float>>>(vectors[v], "tokens", at);
    const auto ref = get<std::vector<float>>(vectors[v], "logits", at);
    if (rows.empty() || static_cast<int>(ref.size()) != p.config.actions)
      throw PolicyError(at + ": needs at least one token and one logit per action");
    TokenMatrix tok(static_cast<Eigen::Index>(rows.size()), p.config.features);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      if (static_cast<int>(rows[r].size()) != p.config.features)
        throw PolicyError(at + ": token " + std::to_string(r) + " has the wrong width");
      for (int c = 0; c < p.config.features; ++c)
        tok(static_cast<Eigen::Index>(r), c) = rows[r][static_cast<std::size_t>(c)];
    }
    VecF out;
    nets[static_cast<std::size_t>(a)].logits(tok, out);
    float worst = 0.0f, scale = 1.0f;
    for (int i = 0; i < p.config.actions; ++i) {
      worst = std::max(worst, std::abs(out[i] - ref[static_cast<std::size_t>(i)]));
      scale = std::max(scale, std::abs(ref[static_cast<std::size_t>(i)]));
    }
    if (!(worst <= kTestVectorRelTol * scale))
      throw PolicyError(at + " disagrees with the engine: max |logit difference| " +
                        std::to_string(worst) + " > " + std::to_string(kTestVectorRelTol * scale));
  }
}

Policy load_policy_unchecked(const std::filesystem::path& manifest_path) {
  const std::string where = manifest_path.filename().string();
  json m;
  try {
    m = json::parse(read_file(manifest_path));
  } catch (const json::exception& e) {
    throw PolicyError(where + ": manifest is not valid JSON: " + e.what());
  }
  Policy p;
  const int n_agents = read_manifest(p, m, where);
  std::filesystem::path weights = manifest_path;
  weights.replace_extension(".safetensors");
  const Safetensors st = read_safetensors(weights);
  const std::string digest = sha256_hex(st.bytes);
  if (digest != p.sha256)
    throw PolicyError(st.name + ": sha256 mismatch: manifest says " + p.sha256 + ", file is " +
                      digest);
  load_agents(p, st, n_agents);
  check_test_vectors(p, m, where, n_agents);
  m.erase("test_vectors");
  p.manifest = std::move(m);
  return p;
}

}  // namespace

std::filesystem::path write_policy(const std::filesystem::path& dir, const PolicyExport& p) {
  static_assert(std::endian::native == std::endian::little, "safetensors are little-endian");
  if (p.name.empty() || p.agents.empty() || p.uav_agent.empty() || p.test_vectors.empty())
    throw PolicyError("write_policy: name, agents, uav_agent and test_vectors are required");
  const ActorConfig& c = p.agents.front().config;
  for (const int a : p.uav_agent)
    if (a < 0 || a >= static_cast<int>(p.agents.size()))
      throw PolicyError("write_policy: uav_agent names an unknown agent");
  const TokenLayout layout{p.observation};
  if (c.features != layout.features())
    throw PolicyError("write_policy: " + std::string(layout.name()) + " has " +
                      std::to_string(layout.features()) + " features, the actors " +
                      std::to_string(c.features));
  // Tensors in name order (the loader accepts any order of data offsets).
  struct Tensor {
    std::vector<int> shape;
    std::uint64_t count = 1;
    const float* data = nullptr;
  };
  std::map<std::string, Tensor> tensors;
  std::vector<ActorWeights> copies = p.agents;  // actor_tensor_data needs a mutable object
  for (std::size_t a = 0; a < copies.size(); ++a) {
    if (copies[a].config.features != c.features || copies[a].config.d_model != c.d_model ||
        copies[a].config.layers != c.layers || copies[a].config.actions != c.actions ||
        copies[a].config.feedforward != c.feedforward || copies[a].config.mlp != c.mlp ||
        copies[a].config.heads != c.heads)
      throw PolicyError("write_policy: agents differ in architecture");
    for (const auto& spec : actor_tensor_specs(c)) {
      const float* d = actor_tensor_data(copies[a], spec.name);
      if (!d) throw PolicyError("write_policy: missing tensor " + spec.name);
      Tensor t{spec.shape, 1, d};
      for (const int x : spec.shape) t.count *= static_cast<std::uint64_t>(x);
      tensors["agents." + std::to_string(a) + "." + spec.name] = t;
    }
  }
  json header = json::object();
  std::uint64_t offset = 0;
  for (const auto& [name, t] : tensors) {
    header[name] = {
        {"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + 4 * t.count}}};
    offset += 4 * t.count;
  }
  header["__metadata__"] = {{"format", "hetuav-policy"}};
  std::string h = header.dump();
  h.append((8 - h.size() % 8) % 8, ' ');
  std::string body(8, '\0');
  std::uint64_t n = h.size();
  for (int i = 0; i < 8; ++i)
    body[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  body += h;
  body.reserve(body.size() + offset);
  for (const auto& [name, t] : tensors)
    body.append(reinterpret_cast<const char*>(t.data), 4 * t.count);

  json vectors = json::array();
  for (const auto& v : p.test_vectors) {
    json rows = json::array();
    for (Eigen::Index r = 0; r < v.tokens.rows(); ++r) {
      json row = json::array();
      for (Eigen::Index col = 0; col < v.tokens.cols(); ++col) row.push_back(v.tokens(r, col));
      rows.push_back(std::move(row));
    }
    vectors.push_back({{"agent", v.agent}, {"tokens", std::move(rows)}, {"logits", v.logits}});
  }
  json mlp = c.mlp;
  json encoding = {{"speed_levels_mps", p.speed_levels_mps},
                   {"directions", {"+y", "-y", "-x", "+x", "still"}},
                   {"index", "speed_level * 5 + direction"}};
  if (p.codebook) {
    if (p.codebook != kCodebookSize)
      throw PolicyError("export: codebook must be 0 or " + std::to_string(kCodebookSize));
    json names = json::array();
    for (int e = 0; e < kCodebookSize; ++e) names.push_back(codebook_entry_name(e));
    encoding["precoding_codebook"] = std::move(names);
    encoding["index"] =
        "(speed_level * 5 + direction) * " + std::to_string(kCodebookSize) + " + codebook_entry";
  }
  const json manifest = {{"name", p.name},
                         {"version", p.version},
                         {"sha256", sha256_hex(body)},
                         {"architecture",
                          {{"features", c.features},
                           {"d_model", c.d_model},
                           {"heads", c.heads},
                           {"layers", c.layers},
                           {"feedforward", c.feedforward},
                           {"mlp", mlp},
                           {"actions", c.actions},
                           {"norm", "post"},
                           {"layer_norm_eps", 1e-5},
                           {"activation", "relu"}}},
                         {"action_encoding", std::move(encoding)},
                         {"observation", {{"features", c.features}, {"layout", layout.name()}}},
                         {"agents", static_cast<int>(p.agents.size())},
                         {"uav_agent", p.uav_agent},
                         {"scenario", p.scenario},
                         {"recipe", p.recipe},
                         {"test_vectors", std::move(vectors)}};

  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  auto put = [&](const std::filesystem::path& path, const std::string& bytes) {
    const std::filesystem::path tmp = path.string() + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      if (!f) throw PolicyError("write_policy: cannot write " + tmp.string());
    }
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw PolicyError("write_policy: cannot rename " + tmp.string() + ": " + ec.message());
  };
  const auto st = dir / (p.name + ".safetensors");
  const auto mf = dir / (p.name + ".json");
  put(st, body);
  put(mf, manifest.dump(1));
  return mf;
}

PolicyRegistry PolicyRegistry::load_dir(const std::filesystem::path& dir) {
  PolicyRegistry r;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return r;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    try {
      r.add(load_policy(e.path()));
    } catch (const std::exception& ex) {
      r.errors_[e.path().filename().string()] = ex.what();
    }
  }
  return r;
}

void PolicyRegistry::add(Policy p) {
  const std::string name = p.name;
  policies_[name] = std::make_shared<const Policy>(std::move(p));
}

const Policy* PolicyRegistry::find(const std::string& name) const {
  const auto it = policies_.find(name);
  return it == policies_.end() ? nullptr : it->second.get();
}

std::vector<std::string> PolicyRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [n, p] : policies_) out.push_back(n);
  return out;
}

}  // namespace hetuav::api
