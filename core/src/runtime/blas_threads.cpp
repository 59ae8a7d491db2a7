#include "hetuav/runtime/blas_threads.hpp"

#include <dlfcn.h>

#include <atomic>
#include <cstdlib>

namespace hetuav {
namespace {

std::atomic<bool> g_chosen{false};

bool apply(int threads) {
  using SetThreads = void (*)(int);
  auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!f) return false;
  f(threads < 1 ? 1 : threads);
  return true;
}

}  // namespace

bool set_blas_threads(int threads) {
  g_chosen = true;
  return apply(threads);
}

void limit_blas_threads_by_default() {
  if (g_chosen.exchange(true)) return;
  if (std::getenv("OPENBLAS_NUM_THREADS") || std::getenv("OMP_NUM_THREADS")) return;
  apply(1);
}

}  // namespace hetuav
