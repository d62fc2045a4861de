#include "pipeline_cache.hpp"

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <system_error>

namespace vqm::gpu::detail {
namespace {

// File layout (host byte order; a file from another byte order fails the device check):
//   0  char[8]  magic "VQMPC01\n"
//   8  u32      vendorID
//  12  u32      deviceID
//  16  u8[16]   pipelineCacheUUID
//  32  u64      payload bytes
//  40  u64      FNV-1a 64 of the payload
//  48  payload  vkGetPipelineCacheData, itself starting with VkPipelineCacheHeaderVersionOne
constexpr char kMagic[8] = {'V', 'Q', 'M', 'P', 'C', '0', '1', '\n'};
constexpr std::size_t kHeaderBytes = 48;
constexpr std::uint64_t kMaxPayload = std::uint64_t(256) << 20;

std::uint64_t fnv1a(std::span<const std::uint8_t> data) {
    std::uint64_t h = 14695981039346656037ull;
    for (std::uint8_t b : data) {
        h ^= b;
        h *= 1099511628211ull;
    }
    return h;
}

template <typename T>
T readAt(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}
template <typename T>
void writeAt(std::uint8_t* p, T v) {
    std::memcpy(p, &v, sizeof(T));
}

std::string hex(const std::uint8_t* p, std::size_t n) {
    static const char digits[] = "0123456789abcdef";
    std::string s;
    for (std::size_t i = 0; i < n; ++i) {
        s += digits[p[i] >> 4];
        s += digits[p[i] & 15];
    }
    return s;
}

}  // namespace

std::filesystem::path pipelineCacheDirectory(const std::filesystem::path& dir) {
    if (!dir.empty()) return dir;
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && xdg[0] == '/')
        return std::filesystem::path(xdg) / "vqm";
    if (const char* home = std::getenv("HOME"); home != nullptr && home[0] != '\0')
        return std::filesystem::path(home) / ".cache" / "vqm";
    return {};
}

std::filesystem::path pipelineCacheFile(const std::filesystem::path& directory,
                                        const DeviceInfo& device) {
    const std::uint32_t ids[2] = {device.vendorID, device.deviceID};
    std::uint8_t idBytes[8];
    for (int i = 0; i < 2; ++i)
        for (int b = 0; b < 4; ++b)
            idBytes[i * 4 + b] = static_cast<std::uint8_t>(ids[i] >> (24 - 8 * b));
    return directory / ("pipeline-" + hex(idBytes, 4) + "-" + hex(idBytes + 4, 4) + "-" +
                        hex(device.pipelineCacheUUID, VK_UUID_SIZE) + ".bin");
}

std::vector<std::uint8_t> loadPipelineCache(const std::filesystem::path& file,
                                            const DeviceInfo& device, std::string& status) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) {
        status = "absent";
        return {};
    }
    const auto size = std::filesystem::file_size(file, ec);
    if (ec || size < kHeaderBytes || size > kHeaderBytes + kMaxPayload) {
        status = "ignored: the file's size does not fit a pipeline cache";
        return {};
    }
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    {
        std::ifstream in(file, std::ios::binary);
        if (!in.read(reinterpret_cast<char*>(bytes.data()),
                     static_cast<std::streamsize>(bytes.size()))) {
            status = "ignored: the file cannot be read";
            return {};
        }
    }
    const std::uint8_t* h = bytes.data();
    if (std::memcmp(h, kMagic, sizeof kMagic) != 0) {
        status = "ignored: not a vqm pipeline cache";
        return {};
    }
    if (readAt<std::uint32_t>(h + 8) != device.vendorID ||
        readAt<std::uint32_t>(h + 12) != device.deviceID ||
        std::memcmp(h + 16, device.pipelineCacheUUID, VK_UUID_SIZE) != 0) {
        status = "ignored: made by another device or driver";
        return {};
    }
    const auto payloadBytes = readAt<std::uint64_t>(h + 32);
    if (payloadBytes != size - kHeaderBytes) {
        status = "ignored: truncated";
        return {};
    }
    std::span<const std::uint8_t> payload(bytes.data() + kHeaderBytes,
                                          static_cast<std::size_t>(payloadBytes));
    if (fnv1a(payload) != readAt<std::uint64_t>(h + 40)) {
        status = "ignored: checksum mismatch (corrupt)";
        return {};
    }
    // The driver's own header (VkPipelineCacheHeaderVersionOne) must describe this device too.
    if (payload.size() < 32 || readAt<std::uint32_t>(payload.data()) < 32 ||
        readAt<std::uint32_t>(payload.data() + 4) != VK_PIPELINE_CACHE_HEADER_VERSION_ONE ||
        readAt<std::uint32_t>(payload.data() + 8) != device.vendorID ||
        readAt<std::uint32_t>(payload.data() + 12) != device.deviceID ||
        std::memcmp(payload.data() + 16, device.pipelineCacheUUID, VK_UUID_SIZE) != 0) {
        status = "ignored: the Vulkan cache header does not match this device";
        return {};
    }
    status = "loaded";
    return {payload.begin(), payload.end()};
}

Status savePipelineCache(const std::filesystem::path& file, const DeviceInfo& device,
                         std::span<const std::uint8_t> data) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
    if (ec)
        return makeError(Errc::io, "cannot create the pipeline cache directory " +
                                       file.parent_path().string() + ": " + ec.message());
    std::vector<std::uint8_t> header(kHeaderBytes);
    std::memcpy(header.data(), kMagic, sizeof kMagic);
    writeAt<std::uint32_t>(header.data() + 8, device.vendorID);
    writeAt<std::uint32_t>(header.data() + 12, device.deviceID);
    std::memcpy(header.data() + 16, device.pipelineCacheUUID, VK_UUID_SIZE);
    writeAt<std::uint64_t>(header.data() + 32, data.size());
    writeAt<std::uint64_t>(header.data() + 40, fnv1a(data));

    // A temporary name of this process's own, so that concurrent writers never interleave; the
    // rename replaces the old file atomically.
    std::filesystem::path tmp = file;
    tmp += ".tmp." + std::to_string(::getpid());
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(header.data()),
                  static_cast<std::streamsize>(header.size()));
        out.write(reinterpret_cast<const char*>(data.data()),
                  static_cast<std::streamsize>(data.size()));
        out.close();
        if (!out) {
            std::filesystem::remove(tmp, ec);
            return makeError(Errc::io, "cannot write the pipeline cache " + tmp.string());
        }
    }
    std::filesystem::rename(tmp, file, ec);
    if (ec) {
        std::error_code ignored;
        std::filesystem::remove(tmp, ignored);
        return makeError(
            Errc::io, "cannot rename the pipeline cache to " + file.string() + ": " + ec.message());
    }
    return {};
}

}  // namespace vqm::gpu::detail
