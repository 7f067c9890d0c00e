// A signed fill (the normal_map shader's two_pass and negative_lights) from
// the shader to the file: the shader says so (PassReport::set_signed_fill),
// the pipeline puts it on the Frame, and a PNG of the frame holds
// 0.5 + 0.5 N as linear codes (docs/design.md, "Plugins"), which
// read_image_planes gives back as they were written.
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

using namespace toonkit;
namespace fs = std::filesystem;

namespace {

Frame render_normal_map(const std::string& mode) {
    static const Scene teapot = make_teapot_scene();
    const Style style = Style::parse(R"({"shader": {"plugin": "normal_map", "mode": ")" + mode +
                                         R"(", "space": "camera"}, "edges": [], "background": [0, 0, 0, 0]})",
                                     "test.json", Registry::global());
    RenderOptions options;
    options.width = 96;
    options.height = 72;
    return render(teapot, style, options, Registry::global());
}

fs::path scratch(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("toonkit_test_signed_fill_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

}  // namespace

TEST(SignedFill, test01_two_pass_and_negative_lights_are_signed_one_pass_is_not) {
    for (const char* mode : {"two_pass", "negative_lights"}) {
        const Frame frame = render_normal_map(mode);
        EXPECT_TRUE(frame.signed_fill) << mode;
        // The teapot's left side faces -X in camera space: negative values are
        // in the image, which a PNG of the plain sRGB fill would clip to 0.
        float lowest = 0.0f;
        for (size_t i = 0; i < size_t(frame.image.width()) * frame.image.height() * 4; ++i)
            lowest = std::min(lowest, frame.image.data()[i]);
        EXPECT_LT(lowest, -0.5f) << mode;
    }
    EXPECT_FALSE(render_normal_map("one_pass").signed_fill);
    const Style toon = Style::parse(R"({"shader": {"plugin": "toon"}})", "toon.json", Registry::global());
    RenderOptions options;
    options.width = 32;
    options.height = 24;
    EXPECT_FALSE(render(make_teapot_scene(), toon, options, Registry::global()).signed_fill);
}

TEST(SignedFill, test02_png_of_a_signed_frame_holds_half_plus_half_n_and_reads_back) {
    const Frame frame = render_normal_map("two_pass");
    const fs::path dir = scratch("png");
    const std::string png = (dir / "n.png").string(), exr = (dir / "n.exr").string();
    WriteOptions options;
    options.bits = 16;
    options.signed_values = frame.signed_fill;
    write_image(png, frame.image, options);
    write_image(exr, frame.image, options);
    const auto from_png = read_image_planes(png);
    const auto from_exr = read_image_planes(exr);
    const char* names[] = {"R", "G", "B"};
    int covered = 0;
    for (int y = 0; y < frame.image.height(); ++y)
        for (int x = 0; x < frame.image.width(); ++x) {
            const float* p = frame.image.pixel(x, y);
            if (p[3] < 1.0f) continue;
            ++covered;
            for (int c = 0; c < 3; ++c) {
                // 16-bit codes of 0.5 + 0.5 v: half a step, 0.5 / 65535, in the code.
                ASSERT_NEAR(from_png.at(names[c]).at(x, y), 0.5f + 0.5f * p[c], 0.5 / 65535 + 1e-7);
                ASSERT_EQ(from_exr.at(names[c]).at(x, y), p[c]);  // EXR: as it is
            }
        }
    EXPECT_GT(covered, 500);
}

TEST(SignedFill, test03_signed_values_go_to_png_or_exr_only) {
    ImageRGBA image(2, 1);
    const fs::path dir = scratch("refuse");
    WriteOptions options;
    options.signed_values = true;
    for (const char* name : {"n.tif", "n.jpg"}) {
        const std::string path = (dir / name).string();
        try {
            write_image(path, image, options);
            FAIL() << name << ": no error";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()).rfind(path + ": a signed image", 0), 0u) << e.what();
        }
        EXPECT_FALSE(fs::exists(path)) << name;
    }
}
