#pragma once
// Host-side helpers that use every core.
#include <cstddef>
#include <functional>

namespace kiln {

// memcpy split across the cores for large copies: reading back a result touches fresh host
// pages, and page faults (slow in VMs) scale with threads where one memcpy does not.
void parallel_copy(void* dst, const void* src, std::size_t bytes);

// Runs body(begin, end) over contiguous blocks of [0, n) on every core (TBB's pool); throws the
// first exception a block threw, the blocks not yet begun cancelled. Each index's result must not
// depend on its block's bounds (they vary from run to run).
void parallel_for(std::size_t n, const std::function<void(std::size_t begin, std::size_t end)>& body);

// Runs task(i) for i in [0, n), at most `width` at once, each on a thread of its own (they wait
// on servers, not cores: width need not be the core count, and a pool's workers are not blocked). Returns once all have
// ended; then throws the first exception a task threw (the others still ran).
void concurrently(std::size_t n, std::size_t width, const std::function<void(std::size_t)>& task);

}  // namespace kiln
