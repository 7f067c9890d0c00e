// test_fingerprint.cpp: the caches' content fingerprints (toonkit/fingerprint.h,
// XXH3-128): every change of content changes them, they do not depend on
// the thread count or the chunking, and a mesh's covers what its derived
// structures depend on and nothing else.
#include "toonkit/fingerprint.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <set>
#include <vector>

using namespace toonkit;

namespace {

std::vector<unsigned char> pattern(size_t n) {
    std::vector<unsigned char> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = static_cast<unsigned char>((i * 2654435761u) >> 13);
    return v;
}

std::pair<uint64_t, uint64_t> key(const Fingerprint& f) { return {f.low, f.high}; }

}  // namespace

TEST(Fingerprint, test01_every_single_bit_and_the_size_count) {
    // Three and a half 1 MiB chunks: flips in the first, a middle and the
    // last (partial) chunk, at chunk seams, and a shorter prefix of the same
    // bytes all give distinct fingerprints, both 64-bit halves in play.
    std::vector<unsigned char> v = pattern((size_t(7) << 19) + 3);
    std::set<std::pair<uint64_t, uint64_t>> seen{key(fingerprint_bytes(v.data(), v.size()))};
    for (size_t at : {size_t(0), size_t(1) << 20, (size_t(1) << 20) - 1, size_t(3) << 20, v.size() - 1}) {
        for (int bit : {0, 7}) {
            v[at] ^= static_cast<unsigned char>(1u << bit);
            EXPECT_TRUE(seen.insert(key(fingerprint_bytes(v.data(), v.size()))).second) << at << " bit " << bit;
            v[at] ^= static_cast<unsigned char>(1u << bit);
        }
    }
    EXPECT_TRUE(seen.insert(key(fingerprint_bytes(v.data(), v.size() - 1))).second);
    EXPECT_TRUE(seen.insert(key(fingerprint_bytes(v.data(), 0))).second);
    EXPECT_EQ(seen.size(), 13u);
    const Fingerprint f = fingerprint_bytes(v.data(), v.size());
    EXPECT_NE(f.low, 0u);
    EXPECT_NE(f.high, 0u);
}

TEST(Fingerprint, test02_the_same_for_any_thread_count) {
    const std::vector<unsigned char> v = pattern(size_t(5) << 20);
    Fingerprint one, two;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = fingerprint_bytes(v.data(), v.size());
    }
    two = fingerprint_bytes(v.data(), v.size());
    EXPECT_EQ(one, two);
}

TEST(Fingerprint, test03_combining_is_ordered) {
    const Fingerprint a{1, 2}, b{3, 4};
    EXPECT_NE(fingerprint_combine(a, b), fingerprint_combine(b, a));
    EXPECT_NE(fingerprint_combine(a, uint64_t(5)), fingerprint_combine(a, uint64_t(6)));
    EXPECT_EQ(fingerprint_combine(a, uint64_t(5)), fingerprint_combine(a, Fingerprint{5, 0}));
}

TEST(Fingerprint, test04_a_mesh_is_its_positions_and_indices) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    m.indices = {0, 1, 2, 1, 3, 2};
    const Fingerprint base = mesh_fingerprint(m);
    Mesh renamed = m;
    renamed.name = "other";
    renamed.normals.assign(4, Vec3(0, 0, 1));
    renamed.uvs.assign(4, Vec2(0.5f));
    EXPECT_EQ(mesh_fingerprint(renamed), base);  // what topology and occluders do not depend on
    Mesh moved = m;
    moved.positions[3].z = 1e-7f;
    EXPECT_NE(mesh_fingerprint(moved), base);
    Mesh rewound = m;
    std::swap(rewound.indices[4], rewound.indices[5]);
    EXPECT_NE(mesh_fingerprint(rewound), base);
    // The same bytes split differently between positions and indices.
    Mesh fewer = m;
    fewer.indices.pop_back();
    EXPECT_NE(mesh_fingerprint(fewer), base);
}
