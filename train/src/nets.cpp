#include "hetuav/train/nets.hpp"

#include <stdexcept>

namespace hetuav::train {

TokenNetImpl::TokenNetImpl(const ActorConfig& c) : config_(c) {
  c.validate();
  embed_ = register_module("embed", torch::nn::Linear(c.features, c.d_model));
  torch::nn::TransformerEncoderLayer layer(
      torch::nn::TransformerEncoderLayerOptions(c.d_model, c.heads)
          .dim_feedforward(c.feedforward)
          .dropout(0.0)
          .activation(torch::kReLU));
  encoder_ = register_module("encoder", torch::nn::TransformerEncoder(
                                            torch::nn::TransformerEncoderOptions(layer, c.layers)));
  mlp_ = register_module("mlp", torch::nn::Sequential());
  int fan = c.d_model;
  for (const int width : c.mlp) {
    mlp_->push_back(torch::nn::Linear(fan, width));
    mlp_->push_back(torch::nn::ReLU());
    fan = width;
  }
  head_ = register_module("head", torch::nn::Linear(fan, c.actions));
}

torch::Tensor TokenNetImpl::forward(const torch::Tensor& tokens) {
  if (tokens.dim() != 3 || tokens.size(2) != config_.features)
    throw std::invalid_argument("TokenNet: tokens must be (B, n, features)");
  auto x = embed_->forward(tokens).transpose(0, 1);  // (n, B, d): LibTorch's layout
  x = encoder_->forward(x);
  return head_->forward(mlp_->forward(x[0]));
}

namespace {
template <typename F>
void for_each_pair(TokenNet& dst, const TokenNet& src, F&& f) {
  torch::NoGradGuard guard;
  auto d = dst->named_parameters(true);
  const auto s = src->named_parameters(true);
  for (const auto& item : s) {
    auto* t = d.find(item.key());
    if (!t) throw std::invalid_argument("network parameter " + item.key() + " missing");
    f(*t, item.value());
  }
}
}  // namespace

void hard_update(TokenNet& dst, const TokenNet& src) {
  for_each_pair(dst, src, [](torch::Tensor& d, const torch::Tensor& s) { d.copy_(s); });
}

void soft_update(TokenNet& dst, const TokenNet& src, double tau) {
  for_each_pair(dst, src, [tau](torch::Tensor& d, const torch::Tensor& s) {
    d.mul_(1.0 - tau).add_(s, tau);
  });
}

ActorWeights to_actor_weights(const TokenNet& net) {
  ActorWeights w;
  w.config = net->config();
  allocate_actor(w);
  const auto params = net->named_parameters(true);
  for (const auto& spec : actor_tensor_specs(w.config)) {
    const auto* t = params.find(spec.name);
    if (!t) throw std::invalid_argument("network has no parameter " + spec.name);
    const torch::Tensor c = t->detach().to(torch::kFloat32).contiguous();
    std::int64_t count = 1;
    for (const int d : spec.shape) count *= d;
    if (c.numel() != count)
      throw std::invalid_argument("parameter " + spec.name + " has the wrong size");
    std::copy_n(c.data_ptr<float>(), count, actor_tensor_data(w, spec.name));
  }
  return w;
}

void load_actor_weights(TokenNet& net, const ActorWeights& w) {
  torch::NoGradGuard ng;
  auto params = net->named_parameters(true);
  ActorWeights copy = w;  // actor_tensor_data needs a mutable object
  for (const auto& spec : actor_tensor_specs(w.config)) {
    auto* t = params.find(spec.name);
    const float* d = actor_tensor_data(copy, spec.name);
    if (!t || !d) throw std::invalid_argument("network has no parameter " + spec.name);
    std::int64_t count = 1;
    for (const int x : spec.shape) count *= x;
    if (t->numel() != count)
      throw std::invalid_argument("parameter " + spec.name + " has the wrong size");
    t->copy_(torch::from_blob(const_cast<float*>(d), t->sizes(), torch::kFloat32));
  }
}

torch::Tensor tokens_tensor(const TokenMatrix& tokens) {
  auto t = torch::empty({1, tokens.rows(), tokens.cols()}, torch::kFloat32);
  std::copy_n(tokens.data(), tokens.size(), t.data_ptr<float>());  // both row-major
  return t;
}

}  // namespace hetuav::train
