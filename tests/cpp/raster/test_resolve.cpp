// test_resolve.cpp: the supersampling resolve's rules per channel
// (toonkit/raster.h, resolve_gbuffer) and the channel groups' backgrounds.
#include "toonkit/error.h"
#include "toonkit/gbuffer.h"
#include "toonkit/raster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

using namespace toonkit;

namespace {

GBuffer block(int w, int h, const std::vector<float>& a, const std::vector<float>& z) {
    GBuffer g(w, h);
    for (const std::string& group : channel_groups()) g.add_group(group);
    std::copy(a.begin(), a.end(), g.plane("A").data());
    std::copy(z.begin(), z.end(), g.plane("Z").data());
    return g;
}

}  // namespace

TEST(Resolve, test01_two_by_two_blocks_follow_the_rules) {
    const float inf = std::numeric_limits<float>::infinity();
    // A 4x2 buffer: the left 2x2 block has three covered samples, the right one.
    GBuffer g = block(4, 2, {0, 0, 0, 0, 0, 0, 0, 0}, {inf, inf, inf, inf, inf, inf, inf, inf});
    auto put = [&](int x, int y, float z, Vec3 n, float albedo, float object, float material) {
        g.plane("A").at(x, y) = 1.0f;
        g.plane("Z").at(x, y) = z;
        g.plane("N.X").at(x, y) = n.x;
        g.plane("N.Y").at(x, y) = n.y;
        g.plane("N.Z").at(x, y) = n.z;
        g.plane("albedo.R").at(x, y) = albedo;
        g.plane("id.object").at(x, y) = object;
        g.plane("id.material").at(x, y) = material;
    };
    put(0, 0, 5, {1, 0, 0}, 0.2f, 2, 5);
    put(1, 0, 3, {0, 1, 0}, 0.4f, 3, 5);
    put(0, 1, 4, {0, 1, 0}, 0.6f, 3, 4);
    g.plane("albedo.R").at(1, 1) = 9.0f;  // on an uncovered sample: must not count
    put(3, 1, 4, {0, 0, 1}, 0.8f, 6, 1);
    const GBuffer r = resolve_gbuffer(g, 2);
    ASSERT_EQ(r.width(), 2);
    ASSERT_EQ(r.height(), 1);
    EXPECT_FLOAT_EQ(r.plane("A").at(0, 0), 0.75f);
    EXPECT_FLOAT_EQ(r.plane("A").at(1, 0), 0.25f);
    EXPECT_EQ(r.plane("Z").at(0, 0), 3.0f);  // nearest covered
    EXPECT_EQ(r.plane("Z").at(1, 0), 4.0f);
    // (1,0,0) + 2 (0,1,0), renormalized.
    EXPECT_FLOAT_EQ(r.plane("N.X").at(0, 0), float(1 / std::sqrt(5.0)));
    EXPECT_FLOAT_EQ(r.plane("N.Y").at(0, 0), float(2 / std::sqrt(5.0)));
    EXPECT_FLOAT_EQ(r.plane("N.Z").at(0, 0), 0.0f);
    EXPECT_FLOAT_EQ(r.plane("N.Z").at(1, 0), 1.0f);
    EXPECT_FLOAT_EQ(r.plane("albedo.R").at(0, 0), (0.2f + 0.4f + 0.6f) / 3);
    EXPECT_FLOAT_EQ(r.plane("albedo.R").at(1, 0), 0.8f);
    EXPECT_EQ(r.plane("id.object").at(0, 0), 3.0f);    // 3 twice, 2 once
    EXPECT_EQ(r.plane("id.material").at(0, 0), 5.0f);  // 5 twice, 4 once
    EXPECT_EQ(r.plane("id.object").at(1, 0), 6.0f);

    // Ties go to the smallest id; nothing covered leaves the background.
    GBuffer t = block(2, 2, {1, 1, 0, 0}, {2, 2, inf, inf});
    t.plane("id.object").at(0, 0) = 9.0f;
    t.plane("id.object").at(1, 0) = 4.0f;
    EXPECT_EQ(resolve_gbuffer(t, 2).plane("id.object").at(0, 0), 4.0f);
    const GBuffer empty = resolve_gbuffer(block(2, 2, {0, 0, 0, 0}, {inf, inf, inf, inf}), 2);
    EXPECT_TRUE(std::isinf(empty.plane("Z").at(0, 0)));
    EXPECT_EQ(empty.plane("A").at(0, 0), 0.0f);
    EXPECT_EQ(empty.plane("N.X").at(0, 0), 0.0f);

    // Opposite normals cancel: the nearest sample's normal is kept, never NaN.
    GBuffer o = block(2, 2, {1, 1, 0, 0}, {3, 2, inf, inf});
    o.plane("N.X").at(0, 0) = 1.0f;
    o.plane("N.X").at(1, 0) = -1.0f;
    EXPECT_EQ(resolve_gbuffer(o, 2).plane("N.X").at(0, 0), -1.0f);

    EXPECT_THROW(resolve_gbuffer(block(3, 2, {0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0}), 2), Error);
}

TEST(GBufferChannels, test01_groups_and_backgrounds) {
    EXPECT_EQ(channel_groups(),
              (std::vector<std::string>{"Z", "N", "Nv", "albedo", "uv", "id", "motion", "NdotL", "A"}));
    EXPECT_TRUE(is_rasterized("motion"));
    EXPECT_FALSE(is_rasterized("NdotL"));
    EXPECT_EQ(channels_of("Nv"), (std::vector<std::string>{"Nv.X", "Nv.Y", "Nv.Z"}));
    EXPECT_EQ(channels_of("id"), (std::vector<std::string>{"id.object", "id.material"}));
    EXPECT_TRUE(is_channel_group("uv"));
    EXPECT_FALSE(is_channel_group("uv.U"));
    EXPECT_THROW(channels_of("normal"), Error);
    GBuffer g(3, 2);
    g.add_group("Z");
    g.add_group("uv");
    EXPECT_TRUE(g.has_group("uv"));
    EXPECT_FALSE(g.has_group("N"));
    EXPECT_TRUE(std::isinf(g.plane("Z").at(2, 1)));
    EXPECT_EQ(g.plane("uv.V").at(2, 1), 0.0f);
    EXPECT_THROW(g.plane("N.X"), Error);
}
