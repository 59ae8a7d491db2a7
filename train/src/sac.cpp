#include "hetuav/train/sac.hpp"

#include <limits>

#include <cmath>
#include <stdexcept>
#include <string>

namespace hetuav::train {

torch::Tensor soft_q_target(const torch::Tensor& rewards, const torch::Tensor& done,
                            const torch::Tensor& next_probs, const torch::Tensor& next_log_probs,
                            const torch::Tensor& q1_next, const torch::Tensor& q2_next,
                            double alpha, double gamma) {
  const auto v = (next_probs * (torch::min(q1_next, q2_next) - alpha * next_log_probs)).sum(1);
  return rewards + gamma * (1.0 - done) * v;
}

torch::Tensor bellman_loss(const torch::Tensor& q, const torch::Tensor& actions,
                           const torch::Tensor& y) {
  const auto qa = q.gather(1, actions.view({-1, 1})).squeeze(1);
  return (qa - y).pow(2).mean();
}

torch::Tensor cql_regulariser(const torch::Tensor& q, const torch::Tensor& actions) {
  const auto qa = q.gather(1, actions.view({-1, 1})).squeeze(1);
  return (torch::logsumexp(q, 1) - qa).mean();
}

torch::Tensor actor_loss(const torch::Tensor& probs, const torch::Tensor& log_probs,
                         const torch::Tensor& q1, const torch::Tensor& q2, double alpha) {
  return (probs * (alpha * log_probs - torch::min(q1, q2))).sum(1).mean();
}

torch::Tensor temperature_loss(const torch::Tensor& log_alpha, const torch::Tensor& probs,
                               const torch::Tensor& log_probs, double target_entropy) {
  const auto neg_entropy = (probs * log_probs).sum(1).detach();
  return -(log_alpha * (neg_entropy + target_entropy)).mean();
}

void SacConfig::validate() const {
  actor.validate();
  critic.validate();
  if (critic.actions != actor.actions || critic.features != actor.features)
    throw std::invalid_argument("sac.critic must have the actor's features and actions");
  auto pos = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("sac.") + name + " must be finite and > 0");
  };
  pos(lr_actor, "lr_actor");
  pos(lr_critic, "lr_critic");
  pos(lr_alpha, "lr_alpha");
  pos(alpha_init, "alpha_init");
  if (!(gamma >= 0.0 && gamma < 1.0)) throw std::invalid_argument("sac.gamma must be in [0, 1)");
  if (!(tau > 0.0 && tau <= 1.0)) throw std::invalid_argument("sac.tau must be in (0, 1]");
  if (!(target_entropy_ratio >= 0.0 && target_entropy_ratio < 1.0))
    throw std::invalid_argument("sac.target_entropy_ratio must be in [0, 1)");
  if (!(grad_clip >= 0.0)) throw std::invalid_argument("sac.grad_clip must be >= 0");
}

SacAgent::SacAgent(const SacConfig& c)
    : c_(c), actor_(c.actor), q1_(c.critic), q2_(c.critic), q1t_(c.critic), q2t_(c.critic) {
  c.validate();
  hard_update(q1t_, q1_);
  hard_update(q2t_, q2_);
  for (auto& p : q1t_->parameters()) p.set_requires_grad(false);
  for (auto& p : q2t_->parameters()) p.set_requires_grad(false);
  log_alpha_ = torch::full({1}, std::log(c.alpha_init), torch::requires_grad());
  restart_learning();
}

void SacAgent::restart_learning() {
  {
    torch::NoGradGuard ng;
    log_alpha_.fill_(std::log(c_.alpha_init));
  }
  opt_actor_ = std::make_unique<torch::optim::Adam>(actor_->parameters(),
                                                    torch::optim::AdamOptions(c_.lr_actor));
  opt_q1_ = std::make_unique<torch::optim::Adam>(q1_->parameters(),
                                                 torch::optim::AdamOptions(c_.lr_critic));
  opt_q2_ = std::make_unique<torch::optim::Adam>(q2_->parameters(),
                                                 torch::optim::AdamOptions(c_.lr_critic));
  opt_alpha_ = std::make_unique<torch::optim::Adam>(std::vector<torch::Tensor>{log_alpha_},
                                                    torch::optim::AdamOptions(c_.lr_alpha));
}

double SacAgent::alpha() const { return std::exp(log_alpha_.item<double>()); }
double SacAgent::target_entropy() const {
  return c_.target_entropy_ratio * std::log(static_cast<double>(c_.actor.actions));
}

namespace {
void step(torch::optim::Adam& opt, const torch::Tensor& loss, TokenNet* net, double clip) {
  opt.zero_grad();
  loss.backward();
  if (net && clip > 0.0) torch::nn::utils::clip_grad_norm_((*net)->parameters(), clip);
  opt.step();
}
}  // namespace

UpdateStats SacAgent::update(const Batch& b, double cql_beta, bool learn_alpha, bool update_actor) {
  UpdateStats st;
  const double alpha = this->alpha();
  torch::Tensor y;
  {
    torch::NoGradGuard ng;
    const auto next_logits = actor_->forward(b.s2);
    const auto next_logp = torch::log_softmax(next_logits, 1);
    y = soft_q_target(b.r, b.done, next_logp.exp(), next_logp, q1t_->forward(b.s2),
                      q2t_->forward(b.s2), alpha, c_.gamma);
  }
  for (auto* pair : {&q1_, &q2_}) {
    auto q = (*pair)->forward(b.s);
    auto loss = bellman_loss(q, b.a, y);
    st.q_loss += loss.item<double>() / 2.0;
    if (cql_beta > 0.0) {
      const auto reg = cql_regulariser(q, b.a);
      st.cql += reg.item<double>() / 2.0;
      loss = loss + cql_beta * reg;
    }
    step(pair == &q1_ ? *opt_q1_ : *opt_q2_, loss, pair, c_.grad_clip);
  }
  const auto logits = actor_->forward(b.s);
  const auto logp = torch::log_softmax(logits, 1);
  const auto probs = logp.exp();
  torch::Tensor q1, q2;
  {
    torch::NoGradGuard ng;
    q1 = q1_->forward(b.s);
    q2 = q2_->forward(b.s);
  }
  const auto aloss = actor_loss(probs, logp, q1, q2, alpha);
  st.actor_loss = aloss.item<double>();
  if (update_actor) step(*opt_actor_, aloss, &actor_, c_.grad_clip);
  {
    torch::NoGradGuard ng;
    st.entropy = -(probs * logp).sum(1).mean().item<double>();
    st.agreement = (logits.argmax(1) == b.a).to(torch::kFloat32).mean().item<double>();
  }
  if (learn_alpha && update_actor)
    step(*opt_alpha_, temperature_loss(log_alpha_, probs.detach(), logp.detach(), target_entropy()),
         nullptr, 0.0);
  soft_update(q1t_, q1_, c_.tau);
  soft_update(q2t_, q2_, c_.tau);
  st.alpha = this->alpha();
  return st;
}

int SacAgent::act(const TokenMatrix& tokens, bool greedy, torch::Generator& gen,
                  const std::vector<char>* allowed) {
  torch::NoGradGuard ng;
  auto logits = actor_->forward(tokens_tensor(tokens))[0];
  if (allowed && !allowed->empty()) {
    const auto n = logits.size(0);
    const auto per_move = n / static_cast<std::int64_t>(allowed->size());
    auto keep = torch::zeros({n}, torch::kBool);
    auto k = keep.accessor<bool, 1>();
    for (std::int64_t a = 0; a < n; ++a)
      k[a] = (*allowed)[static_cast<std::size_t>(a / per_move)] != 0;
    logits = logits.masked_fill(keep.logical_not(), -std::numeric_limits<float>::infinity());
  }
  if (greedy) return static_cast<int>(logits.argmax().item<std::int64_t>());
  const auto probs = torch::softmax(logits, 0);
  return static_cast<int>(torch::multinomial(probs, 1, false, gen).item<std::int64_t>());
}

void SacAgent::save(torch::serialize::OutputArchive& ar) {
  auto put = [&](const char* key, auto& module) {
    torch::serialize::OutputArchive sub;
    module->save(sub);
    ar.write(key, sub);
  };
  put("actor", actor_);
  put("q1", q1_);
  put("q2", q2_);
  put("q1t", q1t_);
  put("q2t", q2t_);
  ar.write("log_alpha", log_alpha_.detach());
  auto put_opt = [&](const char* key, torch::optim::Adam& opt) {
    torch::serialize::OutputArchive sub;
    opt.save(sub);
    ar.write(key, sub);
  };
  put_opt("opt_actor", *opt_actor_);
  put_opt("opt_q1", *opt_q1_);
  put_opt("opt_q2", *opt_q2_);
  put_opt("opt_alpha", *opt_alpha_);
}

void SacAgent::load(torch::serialize::InputArchive& ar) {
  auto get = [&](const char* key, auto& module) {
    torch::serialize::InputArchive sub;
    ar.read(key, sub);
    module->load(sub);
  };
  get("actor", actor_);
  get("q1", q1_);
  get("q2", q2_);
  get("q1t", q1t_);
  get("q2t", q2t_);
  torch::Tensor la;
  ar.read("log_alpha", la);
  {
    torch::NoGradGuard ng;
    log_alpha_.copy_(la);
  }
  auto get_opt = [&](const char* key, torch::optim::Adam& opt) {
    torch::serialize::InputArchive sub;
    ar.read(key, sub);
    opt.load(sub);
  };
  get_opt("opt_actor", *opt_actor_);
  get_opt("opt_q1", *opt_q1_);
  get_opt("opt_q2", *opt_q2_);
  get_opt("opt_alpha", *opt_alpha_);
}

}  // namespace hetuav::train
