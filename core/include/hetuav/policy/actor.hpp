// The per-UAV actor network (the paper's) and its Eigen float32 inference engine.
//
// tokens (n x F) -> Linear(F, d) -> 3 x TransformerEncoderLayer(d, heads, ff, ReLU, post-norm,
// LayerNorm eps 1e-5, no dropout at inference; semantics of LibTorch's layer) -> the self token
// (row 0) -> MLP 256-256-128 with ReLU -> Linear -> logits over the discrete actions.
//
// Tensor names are those of the LibTorch module (see actor_tensor_names): embed.*,
// encoder.layers.{i}.self_attn.{in_proj_weight,in_proj_bias,out_proj.weight,out_proj.bias},
// encoder.layers.{i}.{linear1,linear2,norm1,norm2}.{weight,bias}, mlp.{0,2,4}.*, head.*.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hetuav/policy/observation.hpp"

namespace hetuav {

using MatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using VecF = Eigen::VectorXf;

struct ActorConfig {
  int features = kTokenFeatures;
  int d_model = 64;
  int heads = 4;
  int layers = 3;
  int feedforward = 256;
  std::vector<int> mlp = {256, 256, 128};
  int actions = 25;
  void validate() const;  ///< throws std::invalid_argument naming the bad field
};

struct EncoderLayerWeights {
  MatF in_proj_w;  ///< (3d x d): q, k, v stacked
  VecF in_proj_b;
  MatF out_w;  ///< (d x d)
  VecF out_b;
  MatF lin1_w;  ///< (ff x d)
  VecF lin1_b;
  MatF lin2_w;  ///< (d x ff)
  VecF lin2_b;
  VecF n1_w, n1_b, n2_w, n2_b;
};

struct ActorWeights {
  ActorConfig config;
  MatF embed_w;  ///< (d x F)
  VecF embed_b;
  std::vector<EncoderLayerWeights> layers;
  std::vector<MatF> mlp_w;
  std::vector<VecF> mlp_b;
  MatF head_w;
  VecF head_b;
};

/// Every tensor of one actor with its shape, in a fixed order (the policy-file layout).
struct TensorSpec {
  std::string name;
  std::vector<int> shape;
};
std::vector<TensorSpec> actor_tensor_specs(const ActorConfig& c);
/// Pointer to the storage of a named tensor inside `w` (sized by the config), or null.
float* actor_tensor_data(ActorWeights& w, const std::string& name);
/// Allocates every tensor of `w` at the config's shapes (zeros).
void allocate_actor(ActorWeights& w);
/// An actor with random weights (normal / sqrt(fan-in) per matrix, normal biases) from `seed`:
/// for tests and benchmarks, where only the architecture matters.
std::shared_ptr<const ActorWeights> random_actor(const ActorConfig& config, std::uint64_t seed);

/// Runs one actor. Workspaces grow to the largest token count seen and are then reused, so
/// inference does not allocate after warm-up.
class ActorNetwork {
 public:
  /// Shares the (immutable) weights; each network has its own workspaces, so use one network
  /// per thread.
  explicit ActorNetwork(std::shared_ptr<const ActorWeights> weights);
  const ActorConfig& config() const { return w_->config; }
  /// logits (actions) for one UAV's tokens (n x features, n >= 1).
  void logits(const Eigen::Ref<const TokenMatrix>& tokens, VecF& out);

 private:
  void reserve(int n);
  std::shared_ptr<const ActorWeights> w_;
  MatF x_, q_, k_, v_, att_, o_, tmp_, ff_;
  VecF h1_, h2_;
  int capacity_ = 0;
};

/// Softmax of logits (numerically stable).
void softmax(const VecF& logits, VecF& probs);

/// The calling thread's inference engine for `weights`: each thread keeps one engine
/// (workspaces) per actor it has run, so inference allocates nothing after a thread's first call
/// with those weights. The cache holds the weights it was built for; on a miss it drops the
/// engines of weights nobody else holds any more (a reloaded policy's old actors), so it is
/// bounded by the live actors, and references handed out earlier stay valid while their weights
/// are held.
ActorNetwork& thread_engine(const std::shared_ptr<const ActorWeights>& weights);

class WorkerPool;

/// One swarm decision: UAV k (0 <= k < K = state's UAV count) runs actor `actors[k]` on its own
/// observation (encode_observation_into with `layout`) and gets its action probabilities in
/// probs[k] (probs grows to at least K entries and never shrinks, so each entry keeps its storage
/// between calls of any swarm size; only the first K are this decision's). The UAVs are spread over
/// `pool` when given (each thread uses its own engine and token buffer), else run in the caller;
/// the answer does not depend on which thread ran a UAV. Throws std::invalid_argument if
/// actors.size() != K, an actor is null or its input width is not the layout's.
void swarm_probabilities(const SwarmState& state,
                         const std::vector<std::shared_ptr<const ActorWeights>>& actors,
                         std::vector<VecF>& probs, const TokenLayout& layout = {},
                         WorkerPool* pool = nullptr);

}  // namespace hetuav
