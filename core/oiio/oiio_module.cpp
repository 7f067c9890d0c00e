// oiio_module.cpp: toonkit_oiio.so, every call into OpenImageIO, loaded by
// image_io.cpp only when an image needs it (core/src/io/oiio_module.h says why).
#include "io/oiio_module.h"

#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstring>

namespace toonkit::oiio_module {
namespace {

// OpenImageIO's messages can run over several lines (one per layer that
// reported the problem); toonkit's errors are one line each.
std::string one_line(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    for (size_t at; (at = text.find('\n')) != std::string::npos;) text.replace(at, 1, "; ");
    return text;
}

// A file that starts with the PNG signature but ends before its IHDR chunk
// is complete. OpenImageIO 2.4's PNG reader lets libpng print its own
// "libpng error: ..." line on stderr for it (its error handler returns where
// libpng expects a longjmp), so it is refused here first.
bool truncated_png_header(const std::string& path, std::string& error) {
    static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return false;  // OpenImageIO says why
    unsigned char head[33];
    const size_t got = std::fread(head, 1, sizeof head, f);
    std::fclose(f);
    if (got < 8 || std::memcmp(head, kSignature, 8) != 0) return false;
    if (got == sizeof head && std::memcmp(head + 12, "IHDR", 4) == 0) return false;
    error = got < sizeof head ? "a PNG file of " + std::to_string(got) + " bytes ends before its IHDR header"
                              : std::string("a PNG file whose first chunk is not IHDR");
    return true;
}

bool write_display(const std::string& path, const DisplayImage& image, std::string& error) {
    const OIIO::TypeDesc type = image.sixteen_bit ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(image.width, image.height, image.channels, type);
    spec.attribute("oiio:ColorSpace", image.color_space);
    if (image.unassociated_alpha) spec.attribute("oiio:UnassociatedAlpha", 1);
    if (image.jpeg_quality >= 0) spec.attribute("CompressionQuality", image.jpeg_quality);
    if (image.zip_compression) spec.attribute("compression", "zip");
    auto out = OIIO::ImageOutput::create(path);
    if (!out) {
        error = one_line(OIIO::geterror());
        return false;
    }
    if (!out->open(path, spec)) {
        error = one_line(out->geterror());
        return false;
    }
    const bool wrote = out->write_image(type, image.pixels);
    error = wrote ? "" : out->geterror();
    if (!out->close() && error.empty()) error = out->geterror();
    return wrote && error.empty();
}

bool read(const std::string& path, ReadImage& out, std::string& error) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // keep straight alpha as stored
    if (truncated_png_header(path, error)) return false;
    std::unique_ptr<OIIO::ImageInput> in;
    try {
        in = OIIO::ImageInput::open(path, &config);
    } catch (const std::exception& e) {
        // Some of OpenImageIO's readers throw on a damaged header (its GIF
        // reader sizes a vector from it) instead of reporting an error.
        error = std::string("not a readable image (OpenImageIO's reader threw: ") + e.what() + ")";
        return false;
    }
    if (!in) {
        error = one_line(OIIO::geterror());
        return false;
    }
    const OIIO::ImageSpec spec = in->spec();
    // A damaged header can claim any size: refuse what toonkit would not
    // read (more than 2^28 values, 16384 x 16384 RGBA, 1 GiB of floats)
    // before allocating for it.
    const double values = double(spec.width) * double(spec.height) * double(spec.nchannels);
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth > 1 ||
        values > double(1 << 28)) {
        error = "the header claims " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + " pixels of " +
                std::to_string(spec.nchannels) + " channels" + (spec.depth > 1 ? " in a volume" : "") +
                " (toonkit reads up to 2^28 values, 16384 x 16384 RGBA)";
        return false;
    }
    out.width = spec.width;
    out.height = spec.height;
    out.channels = spec.nchannels;
    out.pixels.assign(size_t(spec.width) * spec.height * spec.nchannels, 0.0f);
    bool read_ok = false;
    try {
        read_ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, out.pixels.data());
    } catch (const std::exception& e) {
        error = std::string("not a readable image (OpenImageIO's reader threw: ") + e.what() + ")";
        return false;
    }
    if (!read_ok) {
        error = one_line(in->geterror());
        return false;
    }
    in->close();
    out.channel_names.clear();
    for (int c = 0; c < spec.nchannels; ++c) out.channel_names.push_back(spec.channel_name(c));
    out.alpha_channel = spec.alpha_channel;
    out.integer_display = (spec.format == OIIO::TypeDesc::UINT8 || spec.format == OIIO::TypeDesc::UINT16) &&
                          std::string(in->format_name()) != "openexr";
    out.color_space = spec.get_string_attribute("oiio:ColorSpace");
    out.gamma = spec.get_float_attribute("oiio:Gamma", 0.0f);
    return true;
}

const Functions kFunctions{kVersion, &write_display, &read};

}  // namespace
}  // namespace toonkit::oiio_module

extern "C" __attribute__((visibility("default"))) const toonkit::oiio_module::Functions* toonkit_oiio_module() {
    return &toonkit::oiio_module::kFunctions;
}
