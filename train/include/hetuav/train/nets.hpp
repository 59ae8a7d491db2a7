// LibTorch networks over entity tokens, with the parameter names of the policy format
// (core/include/hetuav/policy/actor.hpp): embed, encoder.layers.{i}.*, mlp.{0,2,4}, head.
// The actor is this network with the paper's architecture; the critics are the same network
// with their own (possibly lighter) configuration, one output per action (Q values).
#pragma once

#include <torch/torch.h>

#include "hetuav/policy/actor.hpp"

namespace hetuav::train {

class TokenNetImpl : public torch::nn::Module {
 public:
  explicit TokenNetImpl(const ActorConfig& config);
  /// tokens: (B, n, F), the self token first in every row -> (B, actions).
  torch::Tensor forward(const torch::Tensor& tokens);
  const ActorConfig& config() const { return config_; }

 private:
  ActorConfig config_;
  torch::nn::Linear embed_{nullptr};
  torch::nn::TransformerEncoder encoder_{nullptr};
  torch::nn::Sequential mlp_{nullptr};
  torch::nn::Linear head_{nullptr};
};
TORCH_MODULE(TokenNet);

/// dst <- src (parameters and buffers, same configuration).
void hard_update(TokenNet& dst, const TokenNet& src);
/// dst <- tau * src + (1 - tau) * dst.
void soft_update(TokenNet& dst, const TokenNet& src, double tau);
/// The weights in the Eigen engine's layout (copied by parameter name).
ActorWeights to_actor_weights(const TokenNet& net);
/// net <- w (by parameter name; the configurations must match).
void load_actor_weights(TokenNet& net, const ActorWeights& w);
/// A (n x F) token matrix as a (1, n, F) tensor.
torch::Tensor tokens_tensor(const TokenMatrix& tokens);

}  // namespace hetuav::train
