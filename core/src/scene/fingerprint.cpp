// fingerprint.cpp: see toonkit/fingerprint.h.
#include "toonkit/fingerprint.h"

// Header-only: xxHash's functions compiled here, nothing to link.
#define XXH_INLINE_ALL
#include <xxhash.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <vector>

namespace toonkit {

namespace {

Fingerprint of(const XXH128_hash_t& h) { return {h.low64, h.high64}; }

}  // namespace

// Each chunk hashed alone (in parallel), then the size and the chunks'
// hashes in order.
Fingerprint fingerprint_bytes(const void* data, size_t size) {
    constexpr size_t kChunk = size_t(1) << 20;
    const auto* bytes = static_cast<const unsigned char*>(data);
    const size_t chunks = (size + kChunk - 1) / kChunk;
    std::vector<XXH128_hash_t> parts(chunks + 1);
    parts[0] = {uint64_t(size), 0};
    tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
        parts[c + 1] = XXH3_128bits(bytes + c * kChunk, std::min(kChunk, size - c * kChunk));
    });
    return of(XXH3_128bits(parts.data(), parts.size() * sizeof(XXH128_hash_t)));
}

Fingerprint fingerprint_combine(const Fingerprint& seed, const Fingerprint& value) {
    const uint64_t words[4] = {seed.low, seed.high, value.low, value.high};
    return of(XXH3_128bits(words, sizeof words));
}

Fingerprint fingerprint_combine(const Fingerprint& seed, uint64_t value) {
    return fingerprint_combine(seed, Fingerprint{value, 0});
}

Fingerprint mesh_fingerprint(const Mesh& mesh) {
    Fingerprint h = fingerprint_combine(Fingerprint{mesh.positions.size(), 0}, mesh.indices.size());
    h = fingerprint_combine(h, fingerprint_bytes(mesh.positions.data(), mesh.positions.size() * sizeof(Vec3)));
    return fingerprint_combine(h, fingerprint_bytes(mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t)));
}

}  // namespace toonkit
