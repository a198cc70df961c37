#pragma once
// Every Vulkan call's result is checked; a failure names the call and the VkResult.
#include <vulkan/vulkan.h>

#include <string>

namespace kiln::gpu {

const char* vk_result_name(VkResult r);

// Throws kiln::Error (exit 4, or 5 for an out-of-memory result) naming `call` and the result.
void vk_check(VkResult r, const char* call);

}  // namespace kiln::gpu

// KILN_VK(vkCreateBuffer(...)) reports "vkCreateBuffer failed: VK_ERROR_...".
#define KILN_VK(fn, ...) ::kiln::gpu::vk_check(fn(__VA_ARGS__), #fn)
