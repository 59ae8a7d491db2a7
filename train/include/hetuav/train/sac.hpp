// Discrete soft actor-critic (Christodoulou 2019) with the conservative Q-learning regulariser
// (Kumar et al. 2020) for offline distillation: the losses as free functions (tested against
// hand-computed values) and one agent (actor, twin critics, target critics, temperature).
#pragma once

#include <torch/torch.h>
#include <filesystem>

#include "hetuav/train/nets.hpp"

namespace hetuav::train {

/// y = r + gamma (1 - done) sum_a pi'(a) [min(Q1', Q2')(a) - alpha log pi'(a)]   (B)
torch::Tensor soft_q_target(const torch::Tensor& rewards, const torch::Tensor& done,
                            const torch::Tensor& next_probs, const torch::Tensor& next_log_probs,
                            const torch::Tensor& q1_next, const torch::Tensor& q2_next,
                            double alpha, double gamma);
/// mean_b (Q(s_b, a_b) - y_b)^2
torch::Tensor bellman_loss(const torch::Tensor& q, const torch::Tensor& actions,
                           const torch::Tensor& y);
/// CQL(H): mean_b [log sum_a exp Q(s_b, a) - Q(s_b, a_b)]  (a_b: the dataset's action)
torch::Tensor cql_regulariser(const torch::Tensor& q, const torch::Tensor& actions);
/// mean_b sum_a pi(a) [alpha log pi(a) - min(Q1, Q2)(a)]
torch::Tensor actor_loss(const torch::Tensor& probs, const torch::Tensor& log_probs,
                         const torch::Tensor& q1, const torch::Tensor& q2, double alpha);
/// -mean_b log_alpha * (sum_a pi(a) log pi(a) + target_entropy): its gradient raises alpha when
/// the policy's entropy is below the target and lowers it above.
torch::Tensor temperature_loss(const torch::Tensor& log_alpha, const torch::Tensor& probs,
                               const torch::Tensor& log_probs, double target_entropy);

struct SacConfig {
  ActorConfig actor;   ///< the paper's actor (policy format)
  ActorConfig critic;  ///< the critics' network
  double lr_actor = 5e-4;
  double lr_critic = 5e-4;
  double lr_alpha = 5e-4;
  double gamma = 0.99;
  double tau = 0.005;  ///< soft target update rate
  /// Initial entropy temperature (distillation keeps it; online runs learn it). Measured: at
  /// 0.05 the actor saturates onto the critics' early argmax within ~100 updates and its
  /// gradient vanishes (a synthetic imitation task stays at the majority action); 0.3 and 1.0
  /// both reach >= 0.95 agreement there.
  double alpha_init = 0.3;
  /// Target entropy = ratio * log |A| (|A| = actions): below the uniform policy's entropy so the
  /// temperature can fall as the policy sharpens.
  double target_entropy_ratio = 0.3;
  double grad_clip = 10.0;  ///< max gradient norm per network (0: none)
  void validate() const;    ///< throws std::invalid_argument naming the field
};

struct Batch {
  torch::Tensor s, a, r, s2, done;  ///< (B,n,F) float, (B) long, (B), (B,n,F), (B) float 0/1
};

struct UpdateStats {
  double q_loss = 0.0, cql = 0.0, actor_loss = 0.0, alpha = 0.0, entropy = 0.0;
  double agreement = 0.0;  ///< share of the batch where the actor's argmax is the batch action
};

class SacAgent {
 public:
  explicit SacAgent(const SacConfig& config);
  /// One gradient step of the critics (Bellman + cql_beta * CQL), the actor (unless
  /// !update_actor: a critic warm-up under a fixed policy) and (when learn_alpha and the actor
  /// learns) the temperature; then the soft target update.
  UpdateStats update(const Batch& batch, double cql_beta, bool learn_alpha,
                     bool update_actor = true);
  /// An action for one observation (n x F): argmax when greedy, else sampled with `gen`; with
  /// `allowed` (one entry per movement; an action a is movement a / (actions / movements)), only
  /// among the allowed actions.
  int act(const TokenMatrix& tokens, bool greedy, torch::Generator& gen,
          const std::vector<char>* allowed = nullptr);
  /// The temperature back at alpha_init and fresh optimisers at the configured rates: a run that
  /// continues from another stage's networks (which carry that stage's temperature and
  /// optimiser state) learns at its own settings.
  void restart_learning();
  double alpha() const;
  double target_entropy() const;
  TokenNet& actor() { return actor_; }
  void save(torch::serialize::OutputArchive& ar);
  void load(torch::serialize::InputArchive& ar);

 private:
  SacConfig c_;
  TokenNet actor_, q1_, q2_, q1t_, q2t_;
  torch::Tensor log_alpha_;
  std::unique_ptr<torch::optim::Adam> opt_actor_, opt_q1_, opt_q2_, opt_alpha_;
};

}  // namespace hetuav::train
