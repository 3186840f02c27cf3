// hwy::Abort for our header-only use of Highway. Highway's HWY_ASSERT / HWY_DASSERT call it;
// HWY_DASSERT is active in debug builds and under ASan, TSan and MSan (hwy/base.h:
// HWY_IS_DEBUG_BUILD), e.g. the lane-index range checks of TableLookupLanes. The function
// normally lives in libhwy.so, which proxguard deliberately does not link (classify_simd.cpp:
// its load-time CPU probe runs RDTSCP, which valgrind 3.19 cannot decode). Not real-time safe:
// it is only reached when an assertion inside Highway has already failed, and it ends the
// process.
#include <hwy/base.h>

#include <cstdarg>
#include <cstdio>
#include <cstdlib>

namespace hwy {

HWY_NORETURN void HWY_FORMAT(3, 4) Abort(const char* file, int line, const char* format, ...) {
  std::fprintf(stderr, "Highway assertion failed at %s:%d: ", file, line);
  va_list args;
  va_start(args, format);
  std::vfprintf(stderr, format, args);
  va_end(args);
  std::fputc('\n', stderr);
  std::abort();
}

}  // namespace hwy
