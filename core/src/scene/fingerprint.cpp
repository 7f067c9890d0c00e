// fingerprint.cpp: see toonkit/fingerprint.h.
#include "toonkit/fingerprint.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>
#include <vector>

namespace toonkit {

namespace {

constexpr uint64_t kMul1 = 0x9E3779B97F4A7C15ull, kMul2 = 0xC2B2AE3D27D4EB4Full;

uint64_t mix64(uint64_t h) {
    h ^= h >> 33;
    h *= kMul2;
    h ^= h >> 29;
    return h;
}

}  // namespace

// Each 8-byte word goes through a bijective step of one of four lanes, so
// changing one word always changes its lane.
uint64_t fingerprint_bytes(const void* data, size_t size) {
    constexpr size_t kChunk = size_t(1) << 20;
    const auto* bytes = static_cast<const unsigned char*>(data);
    const size_t chunks = (size + kChunk - 1) / kChunk;
    std::vector<uint64_t> chunk_hash(chunks);
    tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
        const unsigned char* p = bytes + c * kChunk;
        const size_t n = std::min(kChunk, size - c * kChunk);
        uint64_t lane[4] = {kMul1, kMul2, ~kMul1, ~kMul2};
        size_t i = 0;
        for (; i + 32 <= n; i += 32)
            for (int k = 0; k < 4; ++k) {
                uint64_t w;
                std::memcpy(&w, p + i + 8 * k, 8);
                lane[k] = mix64((lane[k] ^ w) * kMul1);
            }
        for (int k = 0; i < n; i += 8, k = (k + 1) % 4) {
            uint64_t w = 0;
            std::memcpy(&w, p + i, std::min<size_t>(8, n - i));
            lane[k] = mix64((lane[k] ^ w) * kMul1);
        }
        uint64_t h = n;
        for (uint64_t l : lane) h = mix64((h ^ l) * kMul2);
        chunk_hash[c] = h;
    });
    uint64_t h = size;
    for (uint64_t c : chunk_hash) h = mix64((h ^ c) * kMul1);
    return h;
}

uint64_t fingerprint_combine(uint64_t seed, uint64_t value) { return mix64((seed ^ mix64(value)) * kMul1); }

uint64_t mesh_fingerprint(const Mesh& mesh) {
    uint64_t h = fingerprint_combine(mesh.positions.size(), mesh.indices.size());
    h = fingerprint_combine(h, fingerprint_bytes(mesh.positions.data(), mesh.positions.size() * sizeof(Vec3)));
    return fingerprint_combine(h, fingerprint_bytes(mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t)));
}

}  // namespace toonkit
