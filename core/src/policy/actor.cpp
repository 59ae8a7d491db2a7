#include "hetuav/policy/actor.hpp"

#include <cmath>
#include <iterator>
#include <map>
#include <stdexcept>
#include <utility>

#include "hetuav/model/random.hpp"
#include "hetuav/runtime/worker_pool.hpp"

namespace hetuav {

void ActorConfig::validate() const {
  if (features != kTokenFeatures && features != kTokenFeaturesV2)
    throw std::invalid_argument("features must be 8 (hetuav-tokens-v1) or 15 (hetuav-tokens-v2)");
  if (d_model < 1 || heads < 1 || d_model % heads != 0)
    throw std::invalid_argument("d_model must be a positive multiple of heads");
  if (layers < 0 || layers > 64) throw std::invalid_argument("layers must be in 0..64");
  if (feedforward < 1) throw std::invalid_argument("feedforward must be >= 1");
  for (int m : mlp)
    if (m < 1) throw std::invalid_argument("mlp widths must be >= 1");
  if (actions < 1) throw std::invalid_argument("actions must be >= 1");
}

std::vector<TensorSpec> actor_tensor_specs(const ActorConfig& c) {
  std::vector<TensorSpec> s;
  const int d = c.d_model;
  s.push_back({"embed.weight", {d, c.features}});
  s.push_back({"embed.bias", {d}});
  for (int i = 0; i < c.layers; ++i) {
    const std::string p = "encoder.layers." + std::to_string(i) + ".";
    s.push_back({p + "self_attn.in_proj_weight", {3 * d, d}});
    s.push_back({p + "self_attn.in_proj_bias", {3 * d}});
    s.push_back({p + "self_attn.out_proj.weight", {d, d}});
    s.push_back({p + "self_attn.out_proj.bias", {d}});
    s.push_back({p + "linear1.weight", {c.feedforward, d}});
    s.push_back({p + "linear1.bias", {c.feedforward}});
    s.push_back({p + "linear2.weight", {d, c.feedforward}});
    s.push_back({p + "linear2.bias", {d}});
    s.push_back({p + "norm1.weight", {d}});
    s.push_back({p + "norm1.bias", {d}});
    s.push_back({p + "norm2.weight", {d}});
    s.push_back({p + "norm2.bias", {d}});
  }
  int in = d;
  for (std::size_t j = 0; j < c.mlp.size(); ++j) {
    const std::string p = "mlp." + std::to_string(2 * j) + ".";
    s.push_back({p + "weight", {c.mlp[j], in}});
    s.push_back({p + "bias", {c.mlp[j]}});
    in = c.mlp[j];
  }
  s.push_back({"head.weight", {c.actions, in}});
  s.push_back({"head.bias", {c.actions}});
  return s;
}

void allocate_actor(ActorWeights& w) {
  const ActorConfig& c = w.config;
  c.validate();
  const int d = c.d_model;
  w.embed_w.setZero(d, c.features);
  w.embed_b.setZero(d);
  w.layers.assign(static_cast<std::size_t>(c.layers), {});
  for (auto& L : w.layers) {
    L.in_proj_w.setZero(3 * d, d);
    L.in_proj_b.setZero(3 * d);
    L.out_w.setZero(d, d);
    L.out_b.setZero(d);
    L.lin1_w.setZero(c.feedforward, d);
    L.lin1_b.setZero(c.feedforward);
    L.lin2_w.setZero(d, c.feedforward);
    L.lin2_b.setZero(d);
    L.n1_w.setZero(d);
    L.n1_b.setZero(d);
    L.n2_w.setZero(d);
    L.n2_b.setZero(d);
  }
  w.mlp_w.clear();
  w.mlp_b.clear();
  int in = d;
  for (int m : c.mlp) {
    w.mlp_w.push_back(MatF::Zero(m, in));
    w.mlp_b.push_back(VecF::Zero(m));
    in = m;
  }
  w.head_w.setZero(c.actions, in);
  w.head_b.setZero(c.actions);
}

float* actor_tensor_data(ActorWeights& w, const std::string& name) {
  if (name == "embed.weight") return w.embed_w.data();
  if (name == "embed.bias") return w.embed_b.data();
  if (name == "head.weight") return w.head_w.data();
  if (name == "head.bias") return w.head_b.data();
  const std::string L = "encoder.layers.";
  if (name.rfind(L, 0) == 0) {
    const std::size_t dot = name.find('.', L.size());
    if (dot == std::string::npos) return nullptr;
    const int i = std::atoi(name.substr(L.size(), dot - L.size()).c_str());
    if (i < 0 || i >= static_cast<int>(w.layers.size())) return nullptr;
    auto& l = w.layers[static_cast<std::size_t>(i)];
    const std::string t = name.substr(dot + 1);
    if (t == "self_attn.in_proj_weight") return l.in_proj_w.data();
    if (t == "self_attn.in_proj_bias") return l.in_proj_b.data();
    if (t == "self_attn.out_proj.weight") return l.out_w.data();
    if (t == "self_attn.out_proj.bias") return l.out_b.data();
    if (t == "linear1.weight") return l.lin1_w.data();
    if (t == "linear1.bias") return l.lin1_b.data();
    if (t == "linear2.weight") return l.lin2_w.data();
    if (t == "linear2.bias") return l.lin2_b.data();
    if (t == "norm1.weight") return l.n1_w.data();
    if (t == "norm1.bias") return l.n1_b.data();
    if (t == "norm2.weight") return l.n2_w.data();
    if (t == "norm2.bias") return l.n2_b.data();
    return nullptr;
  }
  for (std::size_t j = 0; j < w.mlp_w.size(); ++j) {
    const std::string p = "mlp." + std::to_string(2 * j) + ".";
    if (name == p + "weight") return w.mlp_w[j].data();
    if (name == p + "bias") return w.mlp_b[j].data();
  }
  return nullptr;
}

ActorNetwork::ActorNetwork(std::shared_ptr<const ActorWeights> weights) : w_(std::move(weights)) {
  if (!w_) throw std::invalid_argument("ActorNetwork: no weights");
  w_->config.validate();
  reserve(32);
}

void ActorNetwork::reserve(int n) {
  if (n <= capacity_) return;
  const int d = w_->config.d_model;
  x_.resize(n, d);
  q_.resize(n, d);
  k_.resize(n, d);
  v_.resize(n, d);
  o_.resize(n, d);
  tmp_.resize(n, d);
  att_.resize(n, n);
  ff_.resize(n, w_->config.feedforward);
  int widest = d;
  for (int m : w_->config.mlp) widest = std::max(widest, m);
  h1_.resize(widest);
  h2_.resize(widest);
  capacity_ = n;
}

namespace {
// Row-wise LayerNorm (biased variance, eps 1e-5) of x, in place.
template <class Block>
void layer_norm(Block x, const VecF& g, const VecF& b) {
  constexpr float kEps = 1e-5f;
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    auto row = x.row(r);
    const float mean = row.mean();
    const float var = (row.array() - mean).square().mean();
    const float inv = 1.0f / std::sqrt(var + kEps);
    row = ((row.array() - mean) * inv * g.transpose().array() + b.transpose().array()).matrix();
  }
}
}  // namespace

void ActorNetwork::logits(const Eigen::Ref<const TokenMatrix>& tokens, VecF& out) {
  const ActorConfig& c = w_->config;
  const int n = static_cast<int>(tokens.rows());
  if (n < 1 || tokens.cols() != c.features)
    throw std::invalid_argument("ActorNetwork: tokens must be n >= 1 rows of 8 features");
  reserve(n);
  const int d = c.d_model, H = c.heads, hd = d / H;
  const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
  auto x = x_.topRows(n);
  x.noalias() = tokens * w_->embed_w.transpose();
  x.rowwise() += w_->embed_b.transpose();
  const int n_layers = static_cast<int>(w_->layers.size());
  for (int li = 0; li < n_layers; ++li) {
    const auto& L = w_->layers[static_cast<std::size_t>(li)];
    // Only the self token (row 0) feeds the MLP, so the last layer computes queries, attention,
    // output projection and feed-forward for row 0 alone (keys and values still use every row).
    const int m = li + 1 == n_layers ? 1 : n;
    auto xm = x.topRows(m);
    auto q = q_.topRows(m), k = k_.topRows(n), v = v_.topRows(n), o = o_.topRows(m);
    q.noalias() = xm * L.in_proj_w.topRows(d).transpose();
    q.rowwise() += L.in_proj_b.head(d).transpose();
    k.noalias() = x * L.in_proj_w.middleRows(d, d).transpose();
    k.rowwise() += L.in_proj_b.segment(d, d).transpose();
    v.noalias() = x * L.in_proj_w.bottomRows(d).transpose();
    v.rowwise() += L.in_proj_b.tail(d).transpose();
    auto att = att_.topLeftCorner(m, n);
    for (int h = 0; h < H; ++h) {
      // (Q K^T) * s in one expression is evaluated through a heap temporary; scale afterwards.
      att.noalias() = q.middleCols(h * hd, hd) * k.middleCols(h * hd, hd).transpose();
      att *= scale;
      for (int r = 0; r < m; ++r) {
        auto row = att.row(r);
        const float mx = row.maxCoeff();
        row = (row.array() - mx).exp().matrix();
        row /= row.sum();
      }
      o.middleCols(h * hd, hd).noalias() = att * v.middleCols(h * hd, hd);
    }
    auto t = tmp_.topRows(m);
    t.noalias() = o * L.out_w.transpose();
    t.rowwise() += L.out_b.transpose();
    xm += t;
    layer_norm(xm, L.n1_w, L.n1_b);
    auto ff = ff_.topRows(m);
    ff.noalias() = xm * L.lin1_w.transpose();
    ff.rowwise() += L.lin1_b.transpose();
    ff = ff.cwiseMax(0.0f);
    t.noalias() = ff * L.lin2_w.transpose();
    t.rowwise() += L.lin2_b.transpose();
    xm += t;
    layer_norm(xm, L.n2_w, L.n2_b);
  }
  // MLP on the self token.
  int width = d;
  h1_.head(d) = x.row(0).transpose();
  for (std::size_t j = 0; j < w_->mlp_w.size(); ++j) {
    const int m = static_cast<int>(w_->mlp_w[j].rows());
    h2_.head(m).noalias() = w_->mlp_w[j] * h1_.head(width);
    h2_.head(m) += w_->mlp_b[j];
    h1_.head(m) = h2_.head(m).cwiseMax(0.0f);
    width = m;
  }
  out.resize(c.actions);
  out.noalias() = w_->head_w * h1_.head(width);
  out += w_->head_b;
}

void softmax(const VecF& logits, VecF& probs) {
  const float m = logits.maxCoeff();
  probs = (logits.array() - m).exp().matrix();
  probs /= probs.sum();
}

std::shared_ptr<const ActorWeights> random_actor(const ActorConfig& config, std::uint64_t seed) {
  ActorWeights w;
  w.config = config;
  allocate_actor(w);
  Rng rng(seed);
  for (const auto& spec : actor_tensor_specs(w.config)) {
    float* p = actor_tensor_data(w, spec.name);
    std::size_t n = 1;
    for (int d : spec.shape) n *= static_cast<std::size_t>(d);
    const double fan = spec.shape.size() == 2 ? spec.shape[1] : 1.0;
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<float>(rng.normal() / std::sqrt(fan));
  }
  return std::make_shared<const ActorWeights>(std::move(w));
}

ActorNetwork& thread_engine(const std::shared_ptr<const ActorWeights>& weights) {
  thread_local std::map<const ActorWeights*,
                        std::pair<std::shared_ptr<const ActorWeights>, ActorNetwork>>
      cache;
  auto it = cache.find(weights.get());
  if (it != cache.end()) return it->second.second;
  for (auto e = cache.begin(); e != cache.end();)
    e = e->second.first.use_count() == 1 ? cache.erase(e) : std::next(e);
  return cache.emplace(weights.get(), std::make_pair(weights, ActorNetwork(weights)))
      .first->second.second;
}

void swarm_probabilities(const SwarmState& state,
                         const std::vector<std::shared_ptr<const ActorWeights>>& actors,
                         std::vector<VecF>& probs, const TokenLayout& layout, WorkerPool* pool) {
  const int K = static_cast<int>(state.uav_positions.size());
  if (static_cast<int>(actors.size()) != K)
    throw std::invalid_argument("swarm_probabilities: one actor per UAV is required");
  for (const auto& a : actors) {
    if (!a) throw std::invalid_argument("swarm_probabilities: null actor");
    if (a->config.features != layout.features())
      throw std::invalid_argument(
          "swarm_probabilities: an actor's input width is not the layout's");
  }
  // Never shrunk: a smaller swarm after a larger one must not free the entries' storage.
  if (probs.size() < static_cast<std::size_t>(K)) probs.resize(static_cast<std::size_t>(K));
  // The GT claims do not depend on the observing UAV: once per decision, read by every worker.
  // (The workers get a pointer: inside the lambda the name of a thread_local would be their
  // own, empty, copy.)
  thread_local std::vector<int> owner;
  const std::vector<int>* claims = nullptr;
  if (layout.version == TokenVersion::kV2) {
    claim_owners(state, owner);
    claims = &owner;
  }
  run_maybe_parallel(pool, K, [&](int k) {
    // Per-thread buffers that only grow: no allocation once warm.
    thread_local TokenMatrix tok;
    thread_local VecF logits;
    const int n = encode_observation_into(state, k, tok, layout, claims);
    thread_engine(actors[static_cast<std::size_t>(k)]).logits(tok.topRows(n), logits);
    softmax(logits, probs[static_cast<std::size_t>(k)]);
  });
}

}  // namespace hetuav
