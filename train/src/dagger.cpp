// DAgger's building blocks: safe choice, labelling, rollouts and the masked cross-entropy.
#include "hetuav/train/dagger.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "hetuav/model/random.hpp"
#include "hetuav/policy/safe_actions.hpp"

namespace hetuav::train {

namespace {

torch::Tensor as_tensor(const std::vector<float>& v, std::vector<std::int64_t> shape) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone();
}

}  // namespace

std::vector<int> choose_safely(const Scenario& sc, const std::vector<Vec2>& positions,
                               const std::vector<int>& previous_moves, const Chooser& choose,
                               int per_move) {
  if (positions.size() != sc.uavs.size())
    throw std::invalid_argument("choose_safely: one position per UAV expected");
  const SafeActions safe = SafeActions::for_model(sc.params);
  std::vector<Vec2> next = positions;
  std::vector<char> mask;
  std::vector<int> actions;
  for (std::size_t k = 0; k < positions.size(); ++k) {
    safe.choices(next, k, mask);
    const int a = choose(k, positions, previous_moves, mask);
    const int move = a / per_move;
    if (move < 0 || move >= safe.moves() || !mask[static_cast<std::size_t>(move)])
      throw std::logic_error("choose_safely: UAV " + std::to_string(k) +
                             " chose a move outside its safe choices");
    actions.push_back(a);
    next[k] = safe.target(next[k], move);
  }
  return actions;
}

void ImitationSet::append(const ImitationSet& o) {
  if (o.tokens != tokens || o.moves != moves || o.features != features)
    throw std::invalid_argument("ImitationSet: appending a set of another shape");
  x.insert(x.end(), o.x.begin(), o.x.end());
  y.insert(y.end(), o.y.begin(), o.y.end());
  mask.insert(mask.end(), o.mask.begin(), o.mask.end());
}

void ImitationSet::save(torch::serialize::OutputArchive& ar) const {
  const auto n = static_cast<std::int64_t>(size());
  ar.write("shape",
           torch::tensor({n, static_cast<std::int64_t>(tokens), static_cast<std::int64_t>(moves),
                          static_cast<std::int64_t>(features)}));
  ar.write("x", as_tensor(x, {n * tokens * features}));
  ar.write("y", torch::tensor(y, torch::kInt64));
  std::vector<float> m(mask.begin(), mask.end());
  ar.write("mask", as_tensor(m, {n * moves}));
}

void ImitationSet::load(torch::serialize::InputArchive& ar) {
  torch::Tensor shape, tx, ty, tm;
  ar.read("shape", shape);
  ar.read("x", tx);
  ar.read("y", ty);
  ar.read("mask", tm);
  const auto n = shape[0].item<std::int64_t>();
  tokens = static_cast<int>(shape[1].item<std::int64_t>());
  moves = static_cast<int>(shape[2].item<std::int64_t>());
  // Sets saved before v2 tokens hold three sizes: they are v1's.
  features = shape.numel() > 3 ? static_cast<int>(shape[3].item<std::int64_t>()) : kTokenFeatures;
  if (tx.numel() != n * tokens * features || ty.numel() != n || tm.numel() != n * moves)
    throw std::runtime_error("ImitationSet: stored tensors do not match their shape");
  tx = tx.contiguous();
  ty = ty.contiguous();
  tm = tm.contiguous();
  x.assign(tx.data_ptr<float>(), tx.data_ptr<float>() + tx.numel());
  y.assign(ty.data_ptr<std::int64_t>(), ty.data_ptr<std::int64_t>() + ty.numel());
  mask.assign(tm.data_ptr<float>(), tm.data_ptr<float>() + tm.numel());
}

void label_state(const Scenario& sc, const std::vector<Vec2>& positions,
                 const std::vector<int>& previous_moves, const std::vector<int>& teacher_moves,
                 std::vector<ImitationSet>& data, const TokenLayout& layout) {
  const std::size_t K = sc.uavs.size();
  if (teacher_moves.size() != K || data.size() != K)
    throw std::invalid_argument("label_state: one teacher move and one set per UAV expected");
  const SwarmState s = swarm_state(sc, positions, previous_moves);
  TokenMatrix tok;
  // Every UAV's row is checked before any is added, so the sets stay aligned state by state.
  std::vector<ImitationSet> rows;
  for (const auto& d : data) rows.emplace_back(d.tokens, d.moves, d.features);
  (void)choose_safely(
      sc, positions, previous_moves,
      [&](std::size_t j, const std::vector<Vec2>&, const std::vector<int>&,
          const std::vector<char>& mask) {
        const int move = teacher_moves[j];
        if (move < 0 || move >= static_cast<int>(mask.size()) ||
            !mask[static_cast<std::size_t>(move)])
          throw std::invalid_argument("label_state: the teacher's move of UAV " +
                                      std::to_string(j) + " is not among its safe choices");
        ImitationSet& d = rows[j];
        encode_observation(s, static_cast<int>(j), tok, layout);
        if (tok.rows() != d.tokens || tok.cols() != d.features ||
            static_cast<int>(mask.size()) != d.moves)
          throw std::invalid_argument("label_state: the set's shape is not the scenario's");
        d.x.insert(d.x.end(), tok.data(), tok.data() + tok.size());
        d.y.push_back(move);
        d.mask.insert(d.mask.end(), mask.begin(), mask.end());
        return move;
      });
  for (std::size_t k = 0; k < K; ++k) data[k].append(rows[k]);
}

std::vector<Vec2> jittered_starts(const Scenario& sc, double radius_m, std::uint64_t seed) {
  std::vector<Vec2> start;
  for (const auto& u : sc.uavs) start.push_back(u.position);
  if (radius_m <= 0.0) return start;
  Rng rng = Rng::keyed({0x4a495454 /* "JITT" */, seed});
  const double D = sc.params.area_m;
  for (int attempt = 0; attempt < 200; ++attempt) {
    std::vector<Vec2> p = start;
    for (auto& q : p) {
      const double r = radius_m * std::sqrt(rng.uniform());
      const double phi = 2.0 * M_PI * rng.uniform();
      q = Vec2(std::clamp(q.x() + r * std::cos(phi), 0.0, D),
               std::clamp(q.y() + r * std::sin(phi), 0.0, D));
    }
    bool apart = true;
    for (std::size_t i = 0; i < p.size() && apart; ++i)
      for (std::size_t j = i + 1; j < p.size() && apart; ++j)
        apart = (p[i] - p[j]).norm() >= sc.params.collision_m;
    if (apart) return p;
  }
  return start;
}

int rollout_and_label(const Scenario& sc, const Teacher& teacher, const Chooser& student,
                      const RolloutOptions& o, std::vector<ImitationSet>& data) {
  const SafeActions safe = SafeActions::for_model(sc.params);
  std::vector<Vec2> pos = jittered_starts(sc, o.start_jitter_m, o.seed);
  const int slots = o.slots > 0 ? o.slots : sc.params.slots;
  int labelled = 0;
  std::vector<int> previous;  // none before the first move
  for (int t = 0; t < slots; ++t) {
    const std::vector<int> taught = teacher(pos);
    label_state(sc, pos, previous, taught, data, o.layout);
    ++labelled;
    Rng rng = Rng::keyed({0x44414747 /* "DAGG" */, o.seed, static_cast<std::uint64_t>(t)});
    const bool by_teacher = rng.uniform() < o.beta;
    const std::vector<int> moves =
        choose_safely(sc, pos, previous,
                      [&](std::size_t k, const std::vector<Vec2>& now,
                          const std::vector<int>& before, const std::vector<char>& mask) {
                        if (rng.uniform() < o.epsilon) {
                          std::vector<int> allowed;
                          for (std::size_t m = 0; m < mask.size(); ++m)
                            if (mask[m]) allowed.push_back(static_cast<int>(m));
                          return allowed[static_cast<std::size_t>(
                              rng.uniform_int(0, static_cast<std::int64_t>(allowed.size()) - 1))];
                        }
                        return by_teacher ? taught[k] : student(k, now, before, mask);
                      });
    for (std::size_t k = 0; k < pos.size(); ++k) pos[k] = safe.target(pos[k], moves[k]);
    previous = moves;
  }
  return labelled;
}

namespace {

// The disallowed moves' logits replaced by a large negative value rather than -inf: the softmax of
// a row stays defined whatever it holds.
torch::Tensor masked_logits(const torch::Tensor& logits, const torch::Tensor& allowed) {
  return logits.masked_fill(allowed.logical_not(), -1e9);
}

// How many rows' best allowed move is the label.
double agreeing(const torch::Tensor& logits, const torch::Tensor& labels,
                const torch::Tensor& allowed) {
  return masked_logits(logits, allowed).argmax(1).eq(labels).sum().item<double>();
}

}  // namespace

torch::Tensor masked_cross_entropy(const torch::Tensor& logits, const torch::Tensor& labels,
                                   const torch::Tensor& allowed) {
  return torch::nn::functional::cross_entropy(masked_logits(logits, allowed), labels);
}

namespace {

struct BatchTensors {
  torch::Tensor x, y, mask;
};

BatchTensors gather(const ImitationSet& d, const std::vector<std::int64_t>& rows) {
  const auto B = static_cast<std::int64_t>(rows.size());
  const std::int64_t per = static_cast<std::int64_t>(d.tokens) * d.features;
  BatchTensors b{torch::empty({B, d.tokens, d.features}, torch::kFloat32),
                 torch::empty({B}, torch::kInt64), torch::empty({B, d.moves}, torch::kBool)};
  float* x = b.x.data_ptr<float>();
  auto* y = b.y.data_ptr<std::int64_t>();
  bool* m = b.mask.data_ptr<bool>();
  for (std::int64_t i = 0; i < B; ++i) {
    const auto r = static_cast<std::size_t>(rows[static_cast<std::size_t>(i)]);
    std::copy_n(d.x.data() + r * static_cast<std::size_t>(per), per, x + i * per);
    y[i] = d.y[r];
    for (int a = 0; a < d.moves; ++a)
      m[i * d.moves + a] =
          d.mask[r * static_cast<std::size_t>(d.moves) + static_cast<std::size_t>(a)] != 0;
  }
  return b;
}

}  // namespace

ImitationStats imitation_epochs(TokenNet& actor, torch::optim::Optimizer& opt,
                                const ImitationSet& d, int epochs, int batch, std::mt19937_64& rng,
                                double grad_clip) {
  ImitationStats st;
  if (d.size() == 0 || epochs <= 0) return st;
  std::vector<std::int64_t> order(static_cast<std::size_t>(d.size()));
  std::iota(order.begin(), order.end(), 0);
  double loss_sum = 0.0, agree = 0.0;
  std::int64_t batches = 0, seen = 0;
  actor->train();
  for (int e = 0; e < epochs; ++e) {
    std::shuffle(order.begin(), order.end(), rng);
    for (std::size_t i = 0; i < order.size(); i += static_cast<std::size_t>(batch)) {
      const std::vector<std::int64_t> rows(
          order.begin() + static_cast<std::ptrdiff_t>(i),
          order.begin() + static_cast<std::ptrdiff_t>(std::min(order.size(), i + batch)));
      const BatchTensors b = gather(d, rows);
      const auto logits = actor->forward(b.x);
      const auto loss = masked_cross_entropy(logits, b.y, b.mask);
      opt.zero_grad();
      loss.backward();
      if (grad_clip > 0.0) torch::nn::utils::clip_grad_norm_(actor->parameters(), grad_clip);
      opt.step();
      loss_sum += loss.item<double>();
      ++batches;
      torch::NoGradGuard ng;
      agree += agreeing(logits, b.y, b.mask);
      seen += static_cast<std::int64_t>(rows.size());
    }
  }
  st.loss = loss_sum / static_cast<double>(batches);
  st.agreement = agree / static_cast<double>(seen);
  return st;
}

double imitation_agreement(TokenNet& actor, const ImitationSet& d) {
  if (d.size() == 0) return 0.0;
  torch::NoGradGuard ng;
  actor->eval();
  double agree = 0.0;
  std::vector<std::int64_t> rows;
  for (int i = 0; i < d.size(); i += 256) {
    rows.resize(static_cast<std::size_t>(std::min(256, d.size() - i)));
    std::iota(rows.begin(), rows.end(), i);
    const BatchTensors b = gather(d, rows);
    agree += agreeing(actor->forward(b.x), b.y, b.mask);
  }
  return agree / d.size();
}

}  // namespace hetuav::train
