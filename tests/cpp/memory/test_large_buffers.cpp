// test_large_buffers.cpp: the region large pixel and mesh buffers come from
// (large_buffers.h): first fit in granules, reuse and coalescing of what is
// given back, the budget of kept memory, and no two live buffers overlapping
// under concurrent use.
#include "memory/large_buffers.h"
#include "toonkit/image.h"
#include "toonkit/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

using namespace toonkit;

namespace {

constexpr size_t kG = LargeBufferRegion::kGranule;
constexpr size_t kMiB = size_t(1) << 20;

size_t granules(size_t bytes) { return (bytes + kG - 1) / kG; }

TEST(LargeBuffers, test01_first_fit_packs_buffers_in_granules) {
    LargeBufferRegion region(16 * kMiB, 64 * kMiB);
    ASSERT_TRUE(region.valid());
    // A 640x480 plane: 1.17 MB, 19 granules, not a whole 2 MiB page.
    const size_t plane = 640 * 480 * sizeof(float);
    ASSERT_EQ(granules(plane), 19u);
    char* a = static_cast<char*>(region.allocate(plane));
    char* b = static_cast<char*>(region.allocate(plane));
    char* c = static_cast<char*>(region.allocate(plane));
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(a) % (2 * kMiB), 0u);  // the region starts on a huge page
    EXPECT_EQ(b - a, ptrdiff_t(19 * kG));
    EXPECT_EQ(c - b, ptrdiff_t(19 * kG));
    EXPECT_TRUE(region.owns(a) && region.owns(c + plane - 1));
    EXPECT_EQ(region.granules_in_use(), 57u);
    // A zero-byte buffer still takes a granule, so it has an address of its own.
    char* empty = static_cast<char*>(region.allocate(0));
    EXPECT_EQ(empty - c, ptrdiff_t(19 * kG));
    region.free(empty, 0);
    region.free(b, plane);
    region.free(a, plane);
    region.free(c, plane);
    EXPECT_EQ(region.granules_in_use(), 0u);
    EXPECT_EQ(region.free_ranges(), 1u);  // every freed range joined its neighbours
}

TEST(LargeBuffers, test02_freed_ranges_are_reused_lowest_first) {
    LargeBufferRegion region(16 * kMiB, 64 * kMiB);
    char* a = static_cast<char*>(region.allocate(4 * kG));
    char* b = static_cast<char*>(region.allocate(4 * kG));
    char* c = static_cast<char*>(region.allocate(4 * kG));
    region.free(b, 4 * kG);
    EXPECT_EQ(region.free_ranges(), 2u);  // the hole and the rest
    // Smaller than the hole: at the hole's start; the hole's rest next.
    char* d = static_cast<char*>(region.allocate(3 * kG));
    EXPECT_EQ(d, b);
    char* e = static_cast<char*>(region.allocate(kG));
    EXPECT_EQ(e, b + 3 * kG);
    // Larger than any hole: after the last buffer.
    char* f = static_cast<char*>(region.allocate(5 * kG));
    EXPECT_EQ(f, c + 4 * kG);
    for (auto [p, n] : {std::pair{a, 4 * kG}, {c, 4 * kG}, {d, 3 * kG}, {e, kG}, {f, 5 * kG}}) region.free(p, n);
    EXPECT_EQ(region.free_ranges(), 1u);
    EXPECT_EQ(region.granules_in_use(), 0u);
}

TEST(LargeBuffers, test03_a_full_region_says_so_and_recovers) {
    LargeBufferRegion region(4 * kMiB, 64 * kMiB);
    void* all = region.allocate(4 * kMiB);
    ASSERT_NE(all, nullptr);
    EXPECT_EQ(region.allocate(1), nullptr);
    EXPECT_EQ(region.allocate(4 * kMiB + 1), nullptr);
    region.free(all, 4 * kMiB);
    EXPECT_NE(region.allocate(4 * kMiB), nullptr);
}

TEST(LargeBuffers, test04_past_the_budget_freed_memory_goes_back_to_the_kernel) {
    // Budget 0: a freed range is dropped, and reads back as zeros (anonymous
    // memory given back is zero-filled when touched again).
    LargeBufferRegion dropping(4 * kMiB, 0);
    auto* p = static_cast<unsigned char*>(dropping.allocate(2 * kMiB));
    std::memset(p, 0xAB, 2 * kMiB);
    dropping.free(p, 2 * kMiB);
    auto* again = static_cast<unsigned char*>(dropping.allocate(2 * kMiB));
    ASSERT_EQ(again, p);
    EXPECT_EQ(*std::max_element(again, again + 2 * kMiB), 0);
    // Within the budget: the same memory, kept as it was (faulted in).
    LargeBufferRegion keeping(4 * kMiB, 64 * kMiB);
    p = static_cast<unsigned char*>(keeping.allocate(2 * kMiB));
    std::memset(p, 0xAB, 2 * kMiB);
    keeping.free(p, 2 * kMiB);
    again = static_cast<unsigned char*>(keeping.allocate(2 * kMiB));
    ASSERT_EQ(again, p);
    EXPECT_EQ(*std::min_element(again, again + 2 * kMiB), 0xAB);
}

TEST(LargeBuffers, test05_concurrent_buffers_never_overlap) {
    LargeBufferRegion region(256 * kMiB, 32 * kMiB);
    constexpr int kThreads = 4, kRounds = 300;
    std::vector<std::thread> threads;
    std::vector<int> failures(kThreads, 0);
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            std::mt19937 rng(uint32_t(t) + 1);
            struct Held {
                unsigned char* p;
                size_t n;
                unsigned char tag;
            };
            std::vector<Held> held;
            for (int r = 0; r < kRounds; ++r) {
                if (held.size() < 6 && rng() % 3 != 0) {
                    const size_t n = 1 + rng() % (3 * kMiB);
                    auto* p = static_cast<unsigned char*>(region.allocate(n));
                    if (!p) continue;
                    const unsigned char tag = static_cast<unsigned char>(t * 64 + r % 64);
                    std::memset(p, tag, n);
                    held.push_back({p, n, tag});
                } else if (!held.empty()) {
                    const size_t k = rng() % held.size();
                    const Held h = held[k];
                    // Another thread writing into this buffer would show here.
                    if (h.p[0] != h.tag || h.p[h.n / 2] != h.tag || h.p[h.n - 1] != h.tag) ++failures[t];
                    region.free(h.p, h.n);
                    held.erase(held.begin() + std::ptrdiff_t(k));
                }
            }
            for (const Held& h : held) {
                if (h.p[0] != h.tag || h.p[h.n - 1] != h.tag) ++failures[t];
                region.free(h.p, h.n);
            }
        });
    }
    for (auto& th : threads) th.join();
    for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[t], 0) << "thread " << t;
    EXPECT_EQ(region.granules_in_use(), 0u);
    EXPECT_EQ(region.free_ranges(), 1u);
}

TEST(LargeBuffers, test06_mesh_and_pixel_vectors_use_the_process_region) {
    LargeBufferRegion& region = large_buffer_region();
    MeshVector<Vec3> big(100000, Vec3(1.0f));  // 1.2 MB
    MeshVector<uint32_t> small(100, 3u);        // under kLargeBufferFromBytes: malloc's
    if (region.valid()) {
        EXPECT_TRUE(region.owns(big.data()));
        EXPECT_FALSE(region.owns(small.data()));
    }
    big.resize(400000, Vec3(2.0f));  // grows: a new buffer, the old one given back
    EXPECT_EQ(big[99999], Vec3(1.0f));
    EXPECT_EQ(big[399999], Vec3(2.0f));
    PixelStorage storage(640 * 480);
    storage[640 * 480 - 1] = 5.0f;
    EXPECT_EQ(storage.back(), 5.0f);
}

}  // namespace
