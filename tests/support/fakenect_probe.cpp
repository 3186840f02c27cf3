// Plays a recording through libfreenect and prints what the depth callback receives, one line
// per frame: "frame <device timestamp> <FNV-1a 64 of the 640x480x2 bytes> <sample 0> <sample
// 640*480-1>". Run with LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect FAKENECT_PATH=DIR so
// that Debian's fakenect library stands in for the real one (tests/unit/perception/recording_test.cpp).
// Usage: fakenect_probe MAX_FRAMES
#include <libfreenect.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

std::vector<std::uint16_t> g_buffer(640 * 480);
int g_frames = 0;

void on_depth(freenect_device*, void* depth, std::uint32_t timestamp) {
  const auto* bytes = static_cast<const unsigned char*>(depth);
  std::uint64_t h = 1469598103934665603ULL;
  for (std::size_t i = 0; i < g_buffer.size() * 2; ++i) h = (h ^ bytes[i]) * 1099511628211ULL;
  const auto* s = static_cast<const std::uint16_t*>(depth);
  std::printf("frame %u %016llx %u %u\n", timestamp, static_cast<unsigned long long>(h), s[0],
              s[g_buffer.size() - 1]);
  ++g_frames;
}

}  // namespace

int main(int argc, char** argv) {
  const int max_frames = argc > 1 ? std::atoi(argv[1]) : 1000;
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, nullptr) < 0) return 10;
  freenect_device* dev = nullptr;
  if (freenect_open_device(ctx, &dev, 0) < 0) return 11;
  freenect_set_depth_mode(dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT));
  freenect_set_depth_buffer(dev, g_buffer.data());
  freenect_set_depth_callback(dev, on_depth);
  freenect_start_depth(dev);
  while (g_frames < max_frames && freenect_process_events(ctx) >= 0) {
  }
  freenect_stop_depth(dev);
  freenect_close_device(dev);
  freenect_shutdown(ctx);
  std::printf("end %d\n", g_frames);
  return 0;
}
