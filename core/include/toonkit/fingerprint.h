// fingerprint.h: 128-bit fingerprints of content, for caches of structures
// derived from a scene (object lines' mesh topology, the toon shader's
// shadow occluders). A cache keyed on content rather than on an address or
// a version number stays right however the content was edited (in place
// from C++, through numpy from Python).
//
// The guarantee: the fingerprints are XXH3-128 (xxHash 0.8, Debian's
// libxxhash), so two different contents share one with a probability of
// about 2^-128 for a pair of contents no one made to collide (a cache holds
// a few entries: a false hit is far less likely than a memory error). It is
// not a cryptographic hash: contents built on purpose to collide can.
#pragma once

#include "toonkit/scene.h"

#include <cstddef>
#include <cstdint>

namespace toonkit {

struct Fingerprint {
    uint64_t low = 0, high = 0;
    friend bool operator==(const Fingerprint&, const Fingerprint&) = default;
};

// Of a byte range; in parallel over fixed 1 MiB chunks joined in order, so
// the value does not depend on the thread count.
Fingerprint fingerprint_bytes(const void* data, size_t size);

// Folds `value` into `seed`; order matters.
Fingerprint fingerprint_combine(const Fingerprint& seed, const Fingerprint& value);
Fingerprint fingerprint_combine(const Fingerprint& seed, uint64_t value);

// Of a mesh's positions and indices, with their sizes (what its shape and
// connectivity depend on; names, normals, UVs and materials are left out).
Fingerprint mesh_fingerprint(const Mesh& mesh);

}  // namespace toonkit
