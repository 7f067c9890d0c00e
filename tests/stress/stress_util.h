// stress_util.h: what every stress test shares: the check that a frame holds
// no NaN, no Inf and no value out of range, scene transforms baked into float
// positions (the way a file at that place or scale would arrive), and the
// comparison of two display images as 8-bit values.
#pragma once

#include "tests/cpp/support/test_util.h"
#include "toonkit/error.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>

namespace stress {

using namespace toonkit;

inline Style style_of(const std::string& json) { return Style::parse(json, "stress.json", Registry::global()); }

inline RenderOptions size_of(int w, int h, int ssaa = 1) {
    RenderOptions o;
    o.width = w;
    o.height = h;
    o.ssaa = ssaa;
    return o;
}

using toonkit::test_support::error_of;

// Colours may exceed 1 by the rounding of compositing's divide by alpha
// (colour / alpha with both in [0, 1]): a few ulps of 1.
constexpr float kRangeSlack = 8.0f * 1.1920929e-7f;

// Checks every channel of a frame and its image: finite, in range. Z is
// +inf exactly where nothing is covered (docs/design.md's background) and finite
// positive elsewhere; normals are unit where covered and 0 where not; ids are
// non-negative integers; coverage, albedo, edges and the image are in [0, 1].
inline void expect_frame_sane(const Frame& f, const std::string& what) {
    SCOPED_TRACE(what);
    const ImageRGBA& im = f.image;
    ASSERT_FALSE(im.empty());
    size_t bad_image = 0;
    for (size_t i = 0; i < size_t(im.width()) * im.height() * 4; ++i) {
        const float v = im.data()[i];
        if (!std::isfinite(v) || v < 0.0f || v > 1.0f + kRangeSlack) ++bad_image;
    }
    EXPECT_EQ(bad_image, 0u) << "image values not finite or outside [0, 1]";
    ASSERT_TRUE(f.aovs.has("A"));
    const Plane& a = f.aovs.plane("A");
    for (const auto& [name, plane] : f.aovs.planes()) {
        size_t bad = 0;
        const bool normal = name.rfind("N.", 0) == 0 || name.rfind("Nv.", 0) == 0;
        for (size_t i = 0; i < plane.size(); ++i) {
            const float v = plane.data()[i];
            const float cover = a.data()[i];
            bool ok;
            if (name == "Z")
                ok = cover > 0.0f ? (std::isfinite(v) && v > 0.0f) : (v == INFINITY);
            else if (normal)
                ok = std::isfinite(v) && std::abs(v) <= 1.0f + 1e-5f && (cover > 0.0f || v == 0.0f);
            else if (name.rfind("id.", 0) == 0)
                ok = std::isfinite(v) && v >= 0.0f && v == std::floor(v);
            else if (name.rfind("uv.", 0) == 0)
                ok = std::isfinite(v);
            else  // A, albedo.*, edges.*
                ok = std::isfinite(v) && v >= 0.0f && v <= 1.0f + kRangeSlack;
            if (!ok) ++bad;
        }
        EXPECT_EQ(bad, 0u) << "channel " << name << " has values not finite or out of range";
    }
    // Unit normals where covered (only at ssaa 1 is every covered pixel one sample).
    for (const char* group : {"N", "Nv"}) {
        const std::string x = std::string(group) + ".X";
        if (!f.aovs.has(x)) continue;
        const Plane& nx = f.aovs.plane(x);
        const Plane& ny = f.aovs.plane(std::string(group) + ".Y");
        const Plane& nz = f.aovs.plane(std::string(group) + ".Z");
        size_t bad = 0;
        for (size_t i = 0; i < nx.size(); ++i) {
            if (!(a.data()[i] > 0.0f)) continue;
            const double len = std::sqrt(double(nx.data()[i]) * nx.data()[i] + double(ny.data()[i]) * ny.data()[i] +
                                         double(nz.data()[i]) * nz.data()[i]);
            if (!(std::abs(len - 1.0) < 1e-5)) ++bad;
        }
        EXPECT_EQ(bad, 0u) << group << " not unit length on covered pixels";
    }
}

// Renders and checks the frame.
inline Frame render_checked(const Scene& scene, const Style& style, const RenderOptions& o, const std::string& what) {
    Frame f = render(scene, style, o, Registry::global());
    expect_frame_sane(f, what);
    return f;
}

// The 8-bit value a PNG of this linear value holds (sRGB-encoded).
inline int to_8bit(float linear) {
    const double v = std::clamp(double(linear), 0.0, 1.0);
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    return int(std::lround(s * 255.0));
}

// One 8-bit RGBA value per pixel channel.
inline std::vector<int> to_8bit(const ImageRGBA& im) {
    std::vector<int> out(size_t(im.width()) * im.height() * 4);
    for (size_t i = 0; i < out.size(); ++i)
        out[i] = (i % 4 == 3) ? int(std::lround(std::clamp(im.data()[i], 0.0f, 1.0f) * 255.0f)) : to_8bit(im.data()[i]);
    return out;
}

// Pixels of `ref` that are within `ring` pixels (Chebyshev) of a pixel whose
// 8-bit value differs from theirs: where an edge of the image lies.
inline std::vector<uint8_t> near_change(const ImageRGBA& ref, int ring) {
    const int w = ref.width(), h = ref.height();
    const auto v = to_8bit(ref);
    auto same = [&](int p, int q) {
        for (int c = 0; c < 4; ++c)
            if (v[size_t(p) * 4 + c] != v[size_t(q) * 4 + c]) return false;
        return true;
    };
    std::vector<uint8_t> change(size_t(w) * h, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h && !same(y * w + x, yy * w + xx))
                        change[size_t(y) * w + x] = 1;
                }
    std::vector<uint8_t> out(change.size(), 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!change[size_t(y) * w + x]) continue;
            for (int dy = -ring + 1; dy < ring; ++dy)
                for (int dx = -ring + 1; dx < ring; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h) out[size_t(yy) * w + xx] = 1;
                }
        }
    return out;
}

struct ImageDiff {
    size_t differing = 0;        // pixels whose 8-bit value differs
    size_t outside_allowed = 0;  // of them, pixels not in the allowed set
    size_t allowed = 0;          // size of the allowed set
    size_t pixels = 0;
};

// Compares `b` (pixel (x, y) read at (mirror ? w-1-x : x, y)) with `a`;
// `allowed` marks the pixels of `a` that may differ.
inline ImageDiff diff_images(const ImageRGBA& a, const ImageRGBA& b, const std::vector<uint8_t>& allowed,
                             bool mirror = false) {
    ImageDiff d;
    const int w = a.width(), h = a.height();
    const auto va = to_8bit(a), vb = to_8bit(b);
    d.pixels = size_t(w) * h;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t p = size_t(y) * w + x, q = size_t(y) * w + (mirror ? w - 1 - x : x);
            bool differ = false;
            for (int c = 0; c < 4; ++c) differ = differ || va[p * 4 + c] != vb[q * 4 + c];
            if (allowed[p]) ++d.allowed;
            if (!differ) continue;
            ++d.differing;
            if (!allowed[p]) ++d.outside_allowed;
        }
    return d;
}

// A similarity transform p -> t + s R p.
struct Similarity {
    double scale = 1.0;
    glm::dmat3 rotation{1.0};
    glm::dvec3 translation{0.0};
    glm::dvec3 apply(const glm::dvec3& p) const { return translation + scale * (rotation * p); }
};

// The scene with every instance's transform and the similarity baked into
// float positions (each rounded once, as a file holding the moved scene would
// give them), normals rotated, lights and cameras moved with it (znear, zfar
// and ymag scaled).
inline Scene transformed(const Scene& in, const Similarity& m) {
    Scene out = in;
    out.meshes.clear();
    out.instances.clear();
    for (const Instance& inst : in.instances) {
        Mesh mesh = in.meshes[inst.mesh];
        const glm::dmat4 o2w(inst.object_to_world);
        const glm::dmat3 nm = glm::transpose(glm::inverse(glm::dmat3(o2w)));
        for (auto& p : mesh.positions) p = Vec3(m.apply(glm::dvec3(o2w * glm::dvec4(glm::dvec3(p), 1.0))));
        for (auto& n : mesh.normals) n = Vec3(glm::normalize(m.rotation * (nm * glm::dvec3(n))));
        if (glm::determinant(glm::dmat3(o2w)) < 0.0)
            for (size_t t = 0; t < mesh.indices.size(); t += 3) std::swap(mesh.indices[t + 1], mesh.indices[t + 2]);
        Instance moved = inst;
        moved.mesh = uint32_t(out.meshes.size());
        moved.object_to_world = Mat4(1.0f);
        out.meshes.push_back(std::move(mesh));
        out.instances.push_back(moved);
    }
    for (auto& l : out.lights) {
        l.position = Vec3(m.apply(glm::dvec3(l.position)));
        l.direction = Vec3(glm::normalize(m.rotation * glm::dvec3(l.direction)));
    }
    for (auto& c : out.cameras) {
        const glm::dmat4 c2w(c.camera_to_world);
        glm::dmat4 moved(1.0);
        for (int k = 0; k < 3; ++k) moved[k] = glm::dvec4(m.rotation * glm::dvec3(c2w[k]), 0.0);
        moved[3] = glm::dvec4(m.apply(glm::dvec3(c2w[3])), 1.0);
        c.camera_to_world = Mat4(moved);
        c.znear = float(double(c.znear) * m.scale);
        c.zfar = float(double(c.zfar) * m.scale);
        c.ymag = float(double(c.ymag) * m.scale);
    }
    return out;
}

inline glm::dmat3 rotation_about(glm::dvec3 axis, double angle) {
    return glm::dmat3(glm::rotate(glm::dmat4(1.0), angle, glm::normalize(axis)));
}

}  // namespace stress
