#pragma once
// Every Vulkan call's result is checked; a failure names the call and the VkResult.
#include <vulkan/vulkan.h>

#include <string>

namespace kiln::gpu {

const char* vk_result_name(VkResult r);

// Throws kiln::Error (exit 4, or 5 for an out-of-memory result) naming `call` and the result.
void vk_check(VkResult r, const char* call);

// The fault-injection hook for tests: with KILN_INJECT_FAULT=CALL[:N] in the environment, the Nth
// (default: first) call of Vulkan function CALL (vkAllocateMemory, vkCreateComputePipelines,
// vkQueueSubmit, ...) is not made and fails with the result a real failure gives (out of device
// memory, an initialisation failure, a lost device). VK_SUCCESS otherwise. Process-wide, as the
// environment is.
VkResult injected_fault(const char* call);

}  // namespace kiln::gpu

// KILN_VK(vkCreateBuffer, args...) calls vkCreateBuffer(args...) and reports "vkCreateBuffer
// failed: VK_ERROR_..." on failure.
#define KILN_VK(fn, ...)                                                  \
  do {                                                                    \
    VkResult kiln_vk_result_ = ::kiln::gpu::injected_fault(#fn);          \
    if (kiln_vk_result_ == VK_SUCCESS) kiln_vk_result_ = fn(__VA_ARGS__); \
    ::kiln::gpu::vk_check(kiln_vk_result_, #fn);                          \
  } while (0)
