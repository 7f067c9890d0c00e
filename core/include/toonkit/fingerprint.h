// fingerprint.h: 64-bit fingerprints of content, for caches of structures
// derived from a scene (object lines' mesh topology, the toon shader's
// shadow occluders). A cache keyed on content rather than on an address or
// a version number stays right however the content was edited (in place
// from C++, through numpy from Python): a different content gives a
// different fingerprint except by a 2^-64 chance. Not a cryptographic hash.
#pragma once

#include "toonkit/scene.h"

#include <cstddef>
#include <cstdint>

namespace toonkit {

// Of a byte range; in parallel over fixed 1 MiB chunks joined in order, so
// the value does not depend on the thread count.
uint64_t fingerprint_bytes(const void* data, size_t size);

// Folds `value` into `seed`; order matters.
uint64_t fingerprint_combine(uint64_t seed, uint64_t value);

// Of a mesh's positions and indices, with their sizes (what its shape and
// connectivity depend on; names, normals, UVs and materials are left out).
uint64_t mesh_fingerprint(const Mesh& mesh);

}  // namespace toonkit
