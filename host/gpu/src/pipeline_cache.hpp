// The on-disk pipeline cache: one file per device, keyed by vendorID, deviceID and
// pipelineCacheUUID in its name and validated against them (and a checksum) when read, so that
// a corrupt or foreign file is ignored rather than handed to the driver.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "vqm/gpu/context.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu::detail {

// The directory that caches go to: `dir` when given, else $XDG_CACHE_HOME/vqm, else
// $HOME/.cache/vqm; empty when none is known.
std::filesystem::path pipelineCacheDirectory(const std::filesystem::path& dir);

// <directory>/pipeline-<vendor>-<device>-<uuid>.bin
std::filesystem::path pipelineCacheFile(const std::filesystem::path& directory,
                                        const DeviceInfo& device);

// The Vulkan cache data in `file` when it is ours, intact and made by this device; empty
// otherwise, with `status` saying why ("absent", "loaded", "ignored: ...").
std::vector<std::uint8_t> loadPipelineCache(const std::filesystem::path& file,
                                            const DeviceInfo& device, std::string& status);

// Writes `data` (vkGetPipelineCacheData) to a temporary file beside `file`, then renames it over.
Status savePipelineCache(const std::filesystem::path& file, const DeviceInfo& device,
                         std::span<const std::uint8_t> data);

}  // namespace vqm::gpu::detail
