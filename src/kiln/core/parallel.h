#pragma once
// Host-side helpers that use every core.
#include <cstddef>

namespace kiln {

// memcpy split across the cores for large copies: reading back a result touches fresh host
// pages, and page faults (slow in VMs) scale with threads where one memcpy does not.
void parallel_copy(void* dst, const void* src, std::size_t bytes);

}  // namespace kiln
