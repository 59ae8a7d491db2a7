#include "hetuav/runtime/process_tuning.hpp"

#include <malloc.h>

#include <mutex>

#include "hetuav/runtime/blas_threads.hpp"

namespace hetuav {

void tune_process() {
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    mallopt(M_TOP_PAD, 16 << 20);
    limit_blas_threads_by_default();
  });
}

}  // namespace hetuav
