#pragma once
// Images as kiln holds them on the host: float32, channels interleaved, rows top to bottom.
#include <cstdint>
#include <string>
#include <vector>

namespace kiln::io {

struct Image {
  int width = 0, height = 0;
  std::vector<std::string> channels;  // names, in storage order
  std::vector<float> pixels;          // width * height * channels.size()

  std::size_t channel_count() const { return channels.size(); }
  float& at(int x, int y, int c) { return pixels[(std::size_t(y) * width + x) * channels.size() + c]; }
  float at(int x, int y, int c) const { return pixels[(std::size_t(y) * width + x) * channels.size() + c]; }
};

}  // namespace kiln::io
