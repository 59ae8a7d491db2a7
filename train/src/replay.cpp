#include "hetuav/train/replay.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace hetuav::train {

using nlohmann::json;

ReplayBuffer::ReplayBuffer(int capacity, int tokens, int features)
    : capacity_(capacity), tokens_(tokens), features_(features) {
  if (capacity < 1 || tokens < 1 || features < 1)
    throw std::invalid_argument("ReplayBuffer: capacity, tokens and features must be >= 1");
  s_ = torch::zeros({capacity, tokens, features});
  s2_ = torch::zeros({capacity, tokens, features});
  a_ = torch::zeros({capacity}, torch::kLong);
  r_ = torch::zeros({capacity});
  done_ = torch::zeros({capacity});
}

void ReplayBuffer::push(const TokenMatrix& s, int a, double r, const TokenMatrix& s2, bool done) {
  if (s.rows() != tokens_ || s2.rows() != tokens_ || s.cols() != features_ ||
      s2.cols() != features_)
    throw std::invalid_argument("ReplayBuffer: observation of the wrong shape");
  const auto i = static_cast<std::int64_t>(next_);
  std::copy_n(s.data(), s.size(), s_[i].data_ptr<float>());
  std::copy_n(s2.data(), s2.size(), s2_[i].data_ptr<float>());
  a_[i] = static_cast<std::int64_t>(a);
  r_[i] = static_cast<float>(r);
  done_[i] = done ? 1.0f : 0.0f;
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

Batch ReplayBuffer::sample(int batch, std::mt19937_64& rng) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer: sample from an empty buffer");
  std::uniform_int_distribution<std::int64_t> pick(0, size_ - 1);
  auto idx = torch::empty({batch}, torch::kLong);
  auto* p = idx.data_ptr<std::int64_t>();
  for (int i = 0; i < batch; ++i) p[i] = pick(rng);
  return {s_.index_select(0, idx), a_.index_select(0, idx), r_.index_select(0, idx),
          s2_.index_select(0, idx), done_.index_select(0, idx)};
}

void ReplayBuffer::save(torch::serialize::OutputArchive& ar) const {
  const auto n = static_cast<std::int64_t>(size_);
  ar.write("s", s_.narrow(0, 0, n));
  ar.write("s2", s2_.narrow(0, 0, n));
  ar.write("a", a_.narrow(0, 0, n));
  ar.write("r", r_.narrow(0, 0, n));
  ar.write("done", done_.narrow(0, 0, n));
  ar.write("next", torch::tensor(static_cast<std::int64_t>(next_)));
}

void ReplayBuffer::load(torch::serialize::InputArchive& ar) {
  torch::Tensor s, s2, a, r, d, nx;
  ar.read("s", s);
  ar.read("s2", s2);
  ar.read("a", a);
  ar.read("r", r);
  ar.read("done", d);
  ar.read("next", nx);
  const auto n = s.size(0);
  if (n > capacity_ || s.size(1) != tokens_ || s.size(2) != features_)
    throw std::runtime_error("ReplayBuffer: checkpoint does not fit this buffer");
  s_.narrow(0, 0, n).copy_(s);
  s2_.narrow(0, 0, n).copy_(s2);
  a_.narrow(0, 0, n).copy_(a);
  r_.narrow(0, 0, n).copy_(r);
  done_.narrow(0, 0, n).copy_(d);
  size_ = static_cast<int>(n);
  next_ = static_cast<int>(nx.item<std::int64_t>()) % capacity_;
}

namespace {
json xy_list(const std::vector<Vec2>& v) {
  json a = json::array();
  for (const auto& p : v) a.push_back({p.x(), p.y()});
  return a;
}
std::vector<Vec2> read_xy(const json& a) {
  std::vector<Vec2> out;
  for (const auto& p : a) {
    if (!p.is_array() || p.size() != 2) throw std::runtime_error("a position is not [x, y]");
    out.emplace_back(p[0].get<double>(), p[1].get<double>());
  }
  return out;
}
}  // namespace

void write_dataset_header(std::ostream& out, const DatasetHeader& h) {
  out << json{{"format", "hetuav-transitions-v1"},
              {"scenario", h.scenario},
              {"uavs", h.uavs},
              {"source", h.source},
              {"precoder", h.precoder}}
             .dump()
      << "\n";
}

void write_transition(std::ostream& out, const Transition& t) {
  out << json{{"episode", t.episode},
              {"seed", t.seed},
              {"slot", t.slot},
              {"positions", xy_list(t.positions)},
              {"actions", t.actions},
              {"rewards", t.rewards},
              {"next_positions", xy_list(t.next_positions)},
              {"done", t.done},
              {"r_sr", t.r_sr},
              {"energy_j", t.energy_j},
              {"objective", t.objective},
              {"precode_status", t.precode_status},
              {"source", t.source}}
             .dump()
      << "\n";
}

std::vector<Transition> read_dataset(const std::filesystem::path& path, DatasetHeader* header,
                                     int expect_uavs) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read dataset " + path.string());
  std::vector<Transition> out;
  std::string line;
  int lineno = 0;
  DatasetHeader h;
  try {
    while (std::getline(in, line)) {
      ++lineno;
      if (line.empty()) continue;
      const json j = json::parse(line);
      if (lineno == 1) {
        if (j.value("format", "") != "hetuav-transitions-v1")
          throw std::runtime_error("not a hetuav-transitions-v1 file");
        h.scenario = j.at("scenario").get<std::string>();
        h.uavs = j.at("uavs").get<int>();
        h.source = j.value("source", "");
        h.precoder = j.value("precoder", "");
        if (expect_uavs > 0 && h.uavs != expect_uavs)
          throw std::runtime_error("dataset has " + std::to_string(h.uavs) + " UAVs, expected " +
                                   std::to_string(expect_uavs));
        continue;
      }
      Transition t;
      t.episode = j.at("episode").get<int>();
      t.seed = j.at("seed").get<std::uint64_t>();
      t.slot = j.at("slot").get<int>();
      t.positions = read_xy(j.at("positions"));
      t.next_positions = read_xy(j.at("next_positions"));
      t.actions = j.at("actions").get<std::vector<int>>();
      t.rewards = j.at("rewards").get<std::vector<double>>();
      t.done = j.at("done").get<bool>();
      t.r_sr = j.value("r_sr", 0.0);
      t.energy_j = j.value("energy_j", 0.0);
      t.objective = j.value("objective", 0.0);
      t.precode_status = j.value("precode_status", "");
      t.source = j.value("source", "");
      const auto K = static_cast<std::size_t>(h.uavs);
      if (t.positions.size() != K || t.next_positions.size() != K || t.actions.size() != K ||
          t.rewards.size() != K)
        throw std::runtime_error("a per-UAV list does not have " + std::to_string(K) + " entries");
      out.push_back(std::move(t));
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + " line " + std::to_string(lineno) + ": " + e.what());
  }
  if (lineno == 0) throw std::runtime_error(path.string() + ": empty dataset");
  if (header) *header = h;
  return out;
}

void push_transitions(const Scenario& sc, const Transition& t, std::vector<ReplayBuffer>& buffers,
                      const TokenLayout& layout) {
  // v1 tokens do not read the moves (and a coupled run's joint actions are not moves).
  const bool v2 = layout.version == TokenVersion::kV2;
  const SwarmState s = swarm_state(sc, t.positions, v2 ? t.previous_actions : std::vector<int>{});
  const SwarmState s2 = swarm_state(sc, t.next_positions, v2 ? t.actions : std::vector<int>{});
  TokenMatrix a, b;
  const std::size_t K = t.actions.size();
  if (buffers.size() != 1 && buffers.size() != K)
    throw std::invalid_argument("push_transitions: need one buffer per UAV or one shared buffer");
  for (std::size_t k = 0; k < K; ++k) {
    encode_observation(s, static_cast<int>(k), a, layout);
    encode_observation(s2, static_cast<int>(k), b, layout);
    buffers[buffers.size() == 1 ? 0 : k].push(a, t.actions[k], t.rewards[k], b, t.done);
  }
}

}  // namespace hetuav::train
