// test_image_io.cpp: round trips through every format, the EXR channel names
// as OpenImageIO's own tool reads them, atomic writes, refusal to overwrite
// an input.
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/math.h"
#include "io/srgb8.h"
#include "tests/cpp/support/test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <filesystem>
#include <fstream>
#include <iterator>

using namespace toonkit;
using toonkit::test_support::error_of;
namespace fs = std::filesystem;

namespace {

// A fresh, empty folder per test.
fs::path scratch(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("toonkit_test_image_io_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

// A ramp through every value, alpha too, so quantization is exercised everywhere.
ImageRGBA ramp(int w, int h) {
    ImageRGBA image(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float* p = image.pixel(x, y);
            p[0] = float(x) / (w - 1);
            p[1] = float(y) / (h - 1);
            p[2] = 0.5f * float(x + y) / (w + h - 2);
            p[3] = 1.0f - float(x) / (w - 1) * 0.75f;
        }
    return image;
}

std::string run(const std::string& command) {
    std::string out;
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return out;
    char buf[4096];
    while (size_t n = fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
    pclose(pipe);
    return out;
}

// The largest error of one sRGB-encoded value after quantization to `levels`
// steps, measured in linear units: half a step, through the steepest part of
// the decoding curve around v (slope bounded by the derivative at v + step).
double srgb_quantization_bound(float linear, int levels) {
    const double step = 0.5 / levels;
    const double v = linear_to_srgb(linear);
    return std::abs(double(srgb_to_linear(float(std::min(1.0, v + step)))) - linear) +
           std::abs(double(srgb_to_linear(float(std::max(0.0, v - step)))) - linear) + 1e-6;
}

void expect_display_round_trip(const std::string& ext, int bits) {
    const fs::path dir = scratch("rt" + ext.substr(1) + std::to_string(bits));
    const std::string path = (dir / ("out" + ext)).string();
    const ImageRGBA image = ramp(67, 41);
    WriteOptions options;
    options.bits = bits;
    write_image(path, image, options);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    ASSERT_EQ(planes.size(), 4u);
    const char* names[] = {"R", "G", "B", "A"};
    const int levels = bits == 8 ? 255 : 65535;
    for (int y = 0; y < 41; ++y)
        for (int x = 0; x < 67; ++x)
            for (int c = 0; c < 4; ++c) {
                const float want = image.pixel(x, y)[c];
                // Alpha is stored linearly: half a step.
                const double tol = c == 3 ? 0.5 / levels + 1e-7 : srgb_quantization_bound(want, levels);
                ASSERT_NEAR(planes.at(names[c]).at(x, y), want, tol) << ext << bits << " " << names[c] << " at " << x << "," << y;
            }
    EXPECT_EQ(listing(dir), std::vector<std::string>{"out" + ext});  // no temporary left
}

}  // namespace

TEST(ImageIO, test01_png8_round_trips_within_quantization) { expect_display_round_trip(".png", 8); }
TEST(ImageIO, test02_png16_round_trips_within_quantization) { expect_display_round_trip(".png", 16); }
TEST(ImageIO, test03_tiff16_round_trips_within_quantization) { expect_display_round_trip(".tif", 16); }

TEST(ImageIO, test04_png_stores_srgb_code_values) {
    // Linear 0.5 is sRGB 0.7354 -> code 188 (IEC 61966-2-1); alpha 0.5 -> 128.
    const fs::path dir = scratch("codes");
    ImageRGBA image(1, 1);
    float* p = image.pixel(0, 0);
    p[0] = 0.5f;
    p[1] = 0.0f;
    p[2] = 1.0f;
    p[3] = 0.5f;
    const std::string path = (dir / "one.png").string();
    write_image(path, image);
    // Read the stored codes as they are (OpenImageIO would premultiply otherwise).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("oiio:ColorSpace"), "sRGB");  // the file's sRGB chunk
    unsigned char code[4];
    ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, code));
    EXPECT_EQ(int(code[0]), 188);
    EXPECT_EQ(int(code[1]), 0);
    EXPECT_EQ(int(code[2]), 255);
    EXPECT_EQ(int(code[3]), 128);
}

namespace {

// A 1x2 16-bit RGBA PNG of raw codes, with OpenImageIO's colour-space tag
// (its PNG writer turns "linear" into gAMA 1.0 and "GammaG" into gAMA 1/G);
// returns the gAMA chunk's value (gamma x 100000), 0 when there is none.
long write_tagged_png16(const std::string& path, const std::string& space, float gamma) {
    OIIO::ImageSpec spec(2, 1, 4, OIIO::TypeDesc::UINT16);
    spec.attribute("oiio:ColorSpace", space);
    if (gamma > 0.0f) spec.attribute("oiio:Gamma", gamma);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    const uint16_t codes[8] = {32768, 0, 65535, 16384, 6554, 65535, 0, 65535};
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT16, codes) || !out->close()) return -1;
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = bytes.find("gAMA");
    if (at == std::string::npos || at + 8 > bytes.size()) return 0;
    long value = 0;
    for (size_t i = at + 4; i < at + 8; ++i) value = value * 256 + (unsigned char)bytes[i];
    return value;
}

}  // namespace

TEST(ImageIO, test05_linear_png_is_read_as_linear) {
    // POV-Ray with File_Gamma=1.0 writes 16-bit PNGs with gAMA 1.0: their
    // codes are linear values, read as they are (code / 65535).
    const fs::path dir = scratch("linear_png");
    const std::string path = (dir / "linear.png").string();
    ASSERT_EQ(write_tagged_png16(path, "linear", 0.0f), 100000);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    EXPECT_FLOAT_EQ(planes.at("R").at(0, 0), 32768.0f / 65535.0f);  // sRGB would give 0.2140
    EXPECT_FLOAT_EQ(planes.at("G").at(0, 0), 0.0f);
    EXPECT_FLOAT_EQ(planes.at("B").at(0, 0), 1.0f);
    EXPECT_FLOAT_EQ(planes.at("A").at(0, 0), 16384.0f / 65535.0f);
    EXPECT_FLOAT_EQ(planes.at("R").at(1, 0), 6554.0f / 65535.0f);
    EXPECT_FLOAT_EQ(read_image_rgba(path).pixel(0, 0)[0], 32768.0f / 65535.0f);
}

TEST(ImageIO, test06_gamma_png_is_decoded_with_its_gamma) {
    // gAMA 1/2.2 (45455): stored = linear^(1/2.2), so linear = stored^2.2.
    // Alpha is a coverage and stays as stored.
    const fs::path dir = scratch("gamma_png");
    const std::string path = (dir / "gamma22.png").string();
    ASSERT_EQ(write_tagged_png16(path, "Gamma2.2", 2.2f), 45455);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    EXPECT_NEAR(planes.at("R").at(0, 0), std::pow(32768.0 / 65535.0, 2.2), 1e-6);  // 0.21765
    EXPECT_NEAR(planes.at("R").at(1, 0), std::pow(6554.0 / 65535.0, 2.2), 1e-7);   // 0.006311
    EXPECT_FLOAT_EQ(planes.at("B").at(0, 0), 1.0f);
    EXPECT_FLOAT_EQ(planes.at("A").at(0, 0), 16384.0f / 65535.0f);
}

TEST(ImageIO, test07_srgb_tagged_png_stays_srgb) {
    // OpenImageIO writes an sRGB chunk (and gAMA 1/2.2 beside it, as PNG
    // asks): the sRGB curve wins, not the power law.
    const fs::path dir = scratch("srgb_png");
    const std::string path = (dir / "srgb.png").string();
    ASSERT_EQ(write_tagged_png16(path, "sRGB", 0.0f), 45455);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    EXPECT_NEAR(planes.at("R").at(0, 0), srgb_to_linear(32768.0f / 65535.0f), 1e-7);  // 0.21404
    EXPECT_NEAR(planes.at("R").at(0, 0), 0.21404, 1e-5);
    EXPECT_FLOAT_EQ(planes.at("A").at(0, 0), 16384.0f / 65535.0f);
}

TEST(ImageIO, test08_signed_png_stores_half_plus_half_v_as_linear_codes) {
    // v = -1, -0.5, 0, 1 -> 0.5 + 0.5 v = 0, 0.25, 0.5, 1 -> 16-bit codes
    // 0, 16384 (16383.75), 32768 (32767.5 rounds up), 65535; alpha 0.5 -> 32768
    // as always; the file says gAMA 1.0, so it reads back as the codes / 65535.
    const fs::path dir = scratch("signed");
    ImageRGBA image(2, 1);
    const float values[8] = {-1.0f, -0.5f, 0.0f, 0.5f, 1.0f, -2.0f, 0.0f, 1.0f};
    std::copy(values, values + 8, image.data());
    const std::string path = (dir / "n.png").string();
    WriteOptions options;
    options.bits = 16;
    options.signed_values = true;
    write_image(path, image, options);
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("oiio:ColorSpace"), "linear");
    uint16_t code[8];
    ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT16, code));
    in->close();
    EXPECT_EQ(int(code[0]), 0);
    EXPECT_EQ(int(code[1]), 16384);
    EXPECT_EQ(int(code[2]), 32768);
    EXPECT_EQ(int(code[3]), 32768);  // alpha 0.5, not encoded
    EXPECT_EQ(int(code[4]), 65535);
    EXPECT_EQ(int(code[5]), 0);  // -2 is clamped to -1
    EXPECT_EQ(int(code[6]), 32768);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    EXPECT_FLOAT_EQ(planes.at("G").at(0, 0), 16384.0f / 65535.0f);
    EXPECT_FLOAT_EQ(planes.at("B").at(0, 0), 32768.0f / 65535.0f);
}

TEST(ImageIO, test09_jpeg_has_no_alpha_and_keeps_colour) {
    const fs::path dir = scratch("jpeg");
    ImageRGBA image(16, 16);
    for (int i = 0; i < 256; ++i) {
        image.data()[i * 4 + 0] = 0.2f;
        image.data()[i * 4 + 1] = 0.5f;
        image.data()[i * 4 + 2] = 0.8f;
        image.data()[i * 4 + 3] = 0.3f;
    }
    const std::string path = (dir / "flat.jpg").string();
    write_image(path, image);
    const std::map<std::string, Plane> planes = read_image_planes(path);
    EXPECT_EQ(planes.size(), 3u);
    EXPECT_FALSE(planes.count("A"));
    // A flat colour survives JPEG to within a couple of code values.
    EXPECT_NEAR(linear_to_srgb(planes.at("G").at(8, 8)), linear_to_srgb(0.5f), 2.0 / 255);
    EXPECT_EQ(read_image_rgba(path).pixel(3, 3)[3], 1.0f);  // alpha 1 when absent
}

TEST(ImageIO, test10_exr_keeps_floats_and_channel_names_exactly) {
    const fs::path dir = scratch("exr");
    const std::string path = (dir / "aovs.exr").string();
    Plane z(5, 3), nx(5, 3), a(5, 3), id(5, 3);
    for (int i = 0; i < 15; ++i) {
        z.data()[i] = i == 7 ? std::numeric_limits<float>::infinity() : 1.0f / 3.0f + float(i) * 1e-7f;
        nx.data()[i] = -0.123456789f * float(i);
        a.data()[i] = float(i % 2);
        id.data()[i] = float(16777215 - i);  // the largest exact integers
    }
    write_exr(path, {{"Z", &z}, {"N.X", &nx}, {"id.object", &id}, {"A", &a}});
    const std::map<std::string, Plane> planes = read_image_planes(path);
    ASSERT_EQ(planes.size(), 4u);
    for (int i = 0; i < 15; ++i) {
        EXPECT_EQ(planes.at("Z").data()[i], z.data()[i]);
        EXPECT_EQ(planes.at("N.X").data()[i], nx.data()[i]);
        EXPECT_EQ(planes.at("id.object").data()[i], id.data()[i]);
        EXPECT_EQ(planes.at("A").data()[i], a.data()[i]);
    }
    // OpenImageIO's own tool sees the names, float type and ZIP compression.
    const std::string info = run("oiiotool --info -v '" + path + "' 2>&1");
    for (const char* name : {"Z", "N.X", "id.object", "A"})
        EXPECT_NE(info.find(name), std::string::npos) << name << " missing in:\n" << info;
    EXPECT_NE(info.find("float"), std::string::npos) << info;
    EXPECT_NE(info.find("zip"), std::string::npos) << info;
    EXPECT_EQ(listing(dir), std::vector<std::string>{"aovs.exr"});
    // In the file a multi-letter last token gets Blender's ".V" channel
    // token (Blender refuses the whole file otherwise); reading strips it.
    EXPECT_NE(info.find("id.object.V"), std::string::npos) << info;
    EXPECT_EQ(info.find("N.X.V"), std::string::npos) << info;
    EXPECT_EQ(info.find("Z.V"), std::string::npos) << info;

    // write_image to .exr: linear R G B A as they are.
    const ImageRGBA image = ramp(9, 4);
    write_image((dir / "rgba.exr").string(), image);
    const ImageRGBA back = read_image_rgba((dir / "rgba.exr").string());
    for (int i = 0; i < 9 * 4 * 4; ++i) ASSERT_EQ(back.data()[i], image.data()[i]);
}

TEST(ImageIO, test11_exr_rejects_mismatched_planes) {
    const fs::path dir = scratch("exrbad");
    Plane a(4, 4), b(4, 5);
    EXPECT_THROW(write_exr((dir / "x.exr").string(), {{"A", &a}, {"Z", &b}}), Error);
    EXPECT_THROW(write_exr((dir / "x.exr").string(), {{"A", &a}, {"A", &a}}), Error);
    EXPECT_TRUE(listing(dir).empty());
}

TEST(ImageIO, test12_failed_writes_leave_nothing_behind) {
    const fs::path dir = scratch("fail");
    const ImageRGBA image = ramp(4, 4);
    // Into a folder that does not exist: an error naming the file.
    const std::string missing = (dir / "no" / "such" / "out.png").string();
    try {
        write_image(missing, image);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()).rfind(missing + ": ", 0), 0u) << e.what();
    }
    EXPECT_THROW(write_file_atomic(missing, "bytes"), Error);
    // Onto a folder: the temporary is written, the rename fails, and the
    // temporary must go.
    fs::create_directory(dir / "taken.png");
    EXPECT_THROW(write_image((dir / "taken.png").string(), image), Error);
    EXPECT_THROW(write_file_atomic((dir / "taken.png").string(), "bytes"), Error);
    EXPECT_EQ(listing(dir), std::vector<std::string>{"taken.png"});
    EXPECT_TRUE(fs::is_directory(dir / "taken.png"));
    // Unknown extension and bad options.
    EXPECT_THROW(write_image((dir / "x.bmp").string(), image), Error);
    WriteOptions twelve;
    twelve.bits = 12;
    EXPECT_THROW(write_image((dir / "x.png").string(), image, twelve), Error);
    EXPECT_EQ(listing(dir), std::vector<std::string>{"taken.png"});
}

TEST(ImageIO, test13_atomic_write_replaces_the_whole_file) {
    const fs::path dir = scratch("atomic");
    const std::string path = (dir / "style.json").string();
    write_file_atomic(path, "first version, longer than the second");
    write_file_atomic(path, "second");
    std::ifstream in(path, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text, "second");
    EXPECT_EQ(listing(dir), std::vector<std::string>{"style.json"});
}

TEST(ImageIO, test14_refuses_to_overwrite_an_input) {
    const fs::path dir = scratch("refuse");
    const std::string scene = (dir / "scene.gltf").string();
    write_file_atomic(scene, "{}");
    // The same file under another spelling, and through a symlink.
    const std::string other = (dir / "." / "sub" / ".." / "scene.gltf").string();
    fs::create_directory(dir / "sub");
    fs::create_symlink(scene, dir / "link.gltf");
    try {
        refuse_overwriting_inputs(other, {"style.json", scene});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(scene), std::string::npos) << e.what();
    }
    EXPECT_THROW(refuse_overwriting_inputs((dir / "link.gltf").string(), {scene}), Error);
    // An output that does not exist yet, spelled differently from an input that does not either.
    EXPECT_THROW(refuse_overwriting_inputs((dir / "sub" / ".." / "new.png").string(), {(dir / "new.png").string()}), Error);
    EXPECT_NO_THROW(refuse_overwriting_inputs((dir / "out.png").string(), {scene, (dir / "style.json").string()}));
}

TEST(ImageIO, test15_read_errors_name_the_file) {
    const fs::path dir = scratch("read");
    const std::string path = (dir / "missing.png").string();
    try {
        read_image_planes(path);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot read: ", 0), 0u) << e.what();
    }
}

TEST(ImageIO, test16_damaged_images_give_one_line_naming_the_file) {
    // Each a different way OpenImageIO 2.4 fails: a PNG cut inside its header
    // (its reader lets libpng print on stderr, so toonkit refuses it first), a
    // GIF header that makes its reader throw, bytes of no known format.
    const fs::path dir = scratch("damaged");
    const std::pair<std::string, std::string> cases[] = {
        {"cut.png", std::string("\x89PNG\r\n\x1a\n\0\0", 10)},
        {"bogus.gif", "GIF89a not really"},
        {"text.png", "this is not a png\n"},
    };
    const char* expected[] = {"a PNG file of 10 bytes ends before its IHDR header",
                              "not a readable image (OpenImageIO's reader threw: ", ""};
    for (size_t i = 0; i < 3; ++i) {
        const std::string path = (dir / cases[i].first).string();
        std::ofstream(path, std::ios::binary) << cases[i].second;
        try {
            read_image_planes(path);
            ADD_FAILURE() << path << ": no error";
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(what.rfind(path + ": cannot read: " + expected[i], 0), 0u) << what;
            EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
        }
    }
}

TEST(ImageIO, test17_write_options_are_checked_once_in_the_callers_terms) {
    EXPECT_EQ(write_options_problem(WriteOptions{}), "");
    WriteOptions o;
    o.bits = 12;
    EXPECT_EQ(write_options_problem(o), "bits: 12 must be 8 or 16");
    EXPECT_EQ(write_options_problem(o, {"--png-bits", "--png-compression", "--jpeg-quality"}),
              "--png-bits: 12 must be 8 or 16");
    o.bits = 16;
    o.png_compression = 10;
    EXPECT_EQ(write_options_problem(o), "png_compression: 10 must be in 0..9");
    o.png_compression = 0;
    o.jpeg_quality = 0;
    EXPECT_EQ(write_options_problem(o), "jpeg_quality: 0 must be in 1..100");
    // write_image makes the same check, naming the file; a JPEG has 8 bits
    // whatever `bits` asks for, and EXR takes none of these options.
    const fs::path dir = scratch("options");
    ImageRGBA image(2, 2);
    const std::string png = (dir / "x.png").string();
    EXPECT_EQ(error_of([&] { write_image(png, image, o); }), png + ": jpeg_quality: 0 must be in 1..100");
    WriteOptions twelve;
    twelve.bits = 12;
    EXPECT_NO_THROW(write_image((dir / "x.jpg").string(), image, twelve));
    EXPECT_NO_THROW(write_image((dir / "x.exr").string(), image, o));
}

TEST(Srgb8, test01_table_matches_the_formula) {
    // Srgb8Table must give lround(linear_to_srgb(v) * 255) for every float:
    // checked at every 61st float in [0, 1] (some 17 million), at the 8 floats
    // on each side of each of its 255 steps, and at the edges.
    const Srgb8Table& table = Srgb8Table::get();
    const auto as_float = [](uint32_t bits) {
        float v;
        std::memcpy(&v, &bits, sizeof v);
        return v;
    };
    size_t checked = 0, mismatches = 0;
    for (uint32_t bits = 0; bits <= 0x3f800000u; bits += 61) {
        const float v = as_float(bits);
        mismatches += table(v) != srgb8_by_formula(v);
        ++checked;
    }
    EXPECT_EQ(mismatches, 0u) << "of " << checked;
    int steps = 0;
    for (uint32_t bits = 1; bits <= 0x3f800000u;) {
        // Jump to the next step by bisection, then look around it.
        const uint8_t here = srgb8_by_formula(as_float(bits));
        if (here == 255) break;
        uint32_t lo = bits, hi = 0x3f800000u;
        while (hi - lo > 1) {
            const uint32_t mid = lo + (hi - lo) / 2;
            (srgb8_by_formula(as_float(mid)) > here ? hi : lo) = mid;
        }
        for (uint32_t b = hi - 8; b <= hi + 8; ++b) ASSERT_EQ(table(as_float(b)), srgb8_by_formula(as_float(b))) << b;
        EXPECT_EQ(int(srgb8_by_formula(as_float(hi))), here + 1) << "one code per step at " << as_float(hi);
        ++steps;
        bits = hi;
    }
    EXPECT_EQ(steps, 255);
    // Hand values: linear 0.5 is sRGB 0.7354 -> 188 (IEC 61966-2-1); the
    // linear segment's end 0.0031308 is 0.04045 -> 10; below 0 and NaN -> 0.
    EXPECT_EQ(int(table(0.5f)), 188);
    EXPECT_EQ(int(table(0.0031308f)), 10);
    EXPECT_EQ(int(table(0.0f)), 0);
    EXPECT_EQ(int(table(-1.0f)), 0);
    EXPECT_EQ(int(table(std::nanf(""))), 0);
    EXPECT_EQ(int(table(1.0f)), 255);
    EXPECT_EQ(int(table(1e30f)), 255);
    EXPECT_EQ(int(table(std::numeric_limits<float>::infinity())), 255);
}
