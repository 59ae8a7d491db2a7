// Stage: why imitation stalls. One UAV's labelled DAgger states (dagger/data.pt) split into the
// earlier rounds (training) and the later ones (held out); fresh actors of several sizes trained
// on each feature set; held-out top-1 agreement against the majority-move rate.
#include <iomanip>
#include <sstream>

#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

namespace {

struct NetSize {
  std::string name;
  ActorConfig config;
};

std::vector<NetSize> net_sizes(int actions) {
  ActorConfig small;
  small.d_model = 32;
  small.heads = 2;
  small.layers = 1;
  small.feedforward = 64;
  small.mlp = {64};
  ActorConfig paper;  // the paper's actor (the defaults)
  ActorConfig wide;
  wide.d_model = 128;
  wide.layers = 2;
  wide.feedforward = 256;
  std::vector<NetSize> v = {{"small (d 32, 1 layer, MLP 64)", small},
                            {"paper (d 64, 3 layers, MLP 256-256-128)", paper},
                            {"wide (d 128, 2 layers, MLP 256-256-128)", wide}};
  for (auto& n : v) n.config.actions = actions;
  return v;
}

// The offsets of every other entity in units of the observing UAV's coverage radius instead of
// the area side: a GT at 1 is on the coverage edge whatever the area (v1 sets).
ImitationSet coverage_units(ImitationSet d) {
  const auto F = static_cast<std::size_t>(d.features);
  const std::size_t per = static_cast<std::size_t>(d.tokens) * F;
  for (std::size_t i = 0; i < static_cast<std::size_t>(d.size()); ++i) {
    float* s = d.x.data() + i * per;
    const float cov = s[6];
    if (!(cov > 0.0f)) continue;
    for (std::size_t r = 1; r < static_cast<std::size_t>(d.tokens); ++r) {
      s[r * F + 4] /= cov;
      s[r * F + 5] /= cov;
    }
  }
  return d;
}

// The first `keep` columns of every token (v2 sets read as v1: its first eight columns are v1's).
ImitationSet first_columns(const ImitationSet& d, int keep) {
  ImitationSet out(d.tokens, d.moves, keep);
  out.y = d.y;
  out.mask = d.mask;
  const auto rows_total = static_cast<std::size_t>(d.size()) * static_cast<std::size_t>(d.tokens);
  out.x.reserve(rows_total * static_cast<std::size_t>(keep));
  for (std::size_t r = 0; r < rows_total; ++r) {
    const float* row = d.x.data() + r * static_cast<std::size_t>(d.features);
    out.x.insert(out.x.end(), row, row + keep);
  }
  return out;
}

// The set with columns [from, to) set to zero (a feature group removed, the width kept).
ImitationSet without(ImitationSet d, int from, int to) {
  const auto F = static_cast<std::size_t>(d.features);
  for (std::size_t r = 0; r < d.x.size() / F; ++r)
    for (auto c = static_cast<std::size_t>(from); c < static_cast<std::size_t>(to); ++c)
      d.x[r * F + c] = 0.0f;
  return d;
}

// The feature sets compared: on v1 states the v1 offsets against offsets in coverage radii; on
// v2 states v1's columns, v2 without each of its groups, and v2 whole.
std::vector<std::pair<std::string, ImitationSet>> feature_sets(const ImitationSet& all) {
  if (all.features == kTokenFeatures)
    return {{"v1 (offsets / D)", all}, {"offsets / own coverage radius", coverage_units(all)}};
  return {{"v1 columns", first_columns(all, kTokenFeatures)},
          {"v2 without coverage-radius offsets", without(all, 8, 10)},
          {"v2 without previous velocities", without(all, 10, 12)},
          {"v2 without claims and coverage flags", without(all, 12, 15)},
          {"v2", all}};
}

ImitationSet rows(const ImitationSet& d, int from, int to) {
  ImitationSet out(d.tokens, d.moves, d.features);
  const std::size_t per = static_cast<std::size_t>(d.tokens) * static_cast<std::size_t>(d.features);
  const auto f = static_cast<std::size_t>(from), t = static_cast<std::size_t>(to);
  out.x.assign(d.x.begin() + static_cast<std::ptrdiff_t>(f * per),
               d.x.begin() + static_cast<std::ptrdiff_t>(t * per));
  out.y.assign(d.y.begin() + static_cast<std::ptrdiff_t>(f),
               d.y.begin() + static_cast<std::ptrdiff_t>(t));
  out.mask.assign(
      d.mask.begin() + static_cast<std::ptrdiff_t>(f * static_cast<std::size_t>(d.moves)),
      d.mask.begin() + static_cast<std::ptrdiff_t>(t * static_cast<std::size_t>(d.moves)));
  return out;
}

double majority_rate(const ImitationSet& d) {
  std::map<std::int64_t, int> count;
  int best = 0;
  for (const auto y : d.y) best = std::max(best, ++count[y]);
  return d.size() ? static_cast<double>(best) / d.size() : 0.0;
}

}  // namespace

void agreement_study(const TrainConfig& c, const fs::path& data_file, int uav, int holdout_from,
                     int epochs, const std::vector<std::string>& sizes, std::ostream& log) {
  auto wanted = [&](const std::string& name) {
    if (sizes.empty()) return true;
    for (const auto& s : sizes)
      if (name.rfind(s + " ", 0) == 0) return true;
    return false;
  };
  set_threads(c);
  const Scenario sc = load_scenario(c);
  torch::serialize::InputArchive ar;
  ar.load_from(data_file.string());
  torch::serialize::InputArchive sub;
  if (uav < 0 || !ar.try_read("uav" + std::to_string(uav), sub))
    throw std::invalid_argument("agreement: " + data_file.string() + " has no UAV " +
                                std::to_string(uav));
  ImitationSet all;
  all.load(sub);
  if (all.size() < 2 || holdout_from <= 0 || holdout_from >= all.size())
    throw std::invalid_argument("agreement: --holdout-from must be in 1..size - 1 (UAV " +
                                std::to_string(uav) + " has " + std::to_string(all.size()) +
                                " labelled states)");
  const auto features = feature_sets(all);
  std::ostringstream md;
  const ImitationSet held = rows(all, holdout_from, all.size());
  md << "UAV " << uav << ": " << holdout_from << " training states, " << held.size()
     << " held out (later rounds), " << epochs << " epochs, batch " << c.dagger_batch << ", Adam "
     << c.dagger_lr << "; majority-move rate of the held-out states " << std::setprecision(3)
     << majority_rate(held) << "\n\n"
     << "| features | network | training agreement | held-out agreement | s |\n"
     << "|---|---|---|---|---|\n";
  Progress progress;
  for (const auto& [fname, set] : features) {
    const ImitationSet train_set = rows(set, 0, holdout_from);
    const ImitationSet held_set = rows(set, holdout_from, set.size());
    for (const auto& net : net_sizes(all.moves)) {
      if (!wanted(net.name)) continue;
      progress.show("agreement: " + fname + ", " + net.name);
      torch::manual_seed(c.seed);
      ActorConfig config = net.config;
      config.features = set.features;
      TokenNet actor(config);
      torch::optim::Adam opt(actor->parameters(), torch::optim::AdamOptions(c.dagger_lr));
      std::mt19937_64 rng(c.seed);
      const auto t = Clock::now();
      const ImitationStats st =
          imitation_epochs(actor, opt, train_set, epochs, c.dagger_batch, rng, c.sac.grad_clip);
      const double held_agree = imitation_agreement(actor, held_set);
      md << "| " << fname << " | " << net.name << " | " << std::fixed << std::setprecision(3)
         << imitation_agreement(actor, train_set) << " | " << held_agree << " | "
         << std::setprecision(0) << secs_since(t) << " |\n";
      (void)st;
      log << "agreement: " << fname << ", " << net.name << ": held out " << held_agree << "\n";
    }
  }
  const fs::path dir = fs::path(c.out) / "agreement";
  fs::create_directories(dir);
  std::ofstream(dir / ("uav" + std::to_string(uav) + "-" + std::to_string(epochs) + "epochs.md"))
      << md.str();
  log << md.str();
}

}  // namespace hetuav::train
