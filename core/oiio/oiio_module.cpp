// oiio_module.cpp: toonkit_oiio.so, every call into OpenImageIO, loaded by
// image_io.cpp only when an image needs it (core/src/oiio_module.h says why).
#include "oiio_module.h"

#include <OpenImageIO/imageio.h>

namespace toonkit::oiio_module {
namespace {

bool write_display(const std::string& path, const DisplayImage& image, std::string& error) {
    const OIIO::TypeDesc type = image.sixteen_bit ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(image.width, image.height, image.channels, type);
    // OpenImageIO's PNG writer turns "linear" into gAMA 1.0, "sRGB" into an sRGB chunk.
    spec.attribute("oiio:ColorSpace", image.color_space);
    if (image.unassociated_alpha) spec.attribute("oiio:UnassociatedAlpha", 1);
    if (image.png_compression >= 0) spec.attribute("png:compressionLevel", image.png_compression);
    if (image.jpeg_quality >= 0) spec.attribute("CompressionQuality", image.jpeg_quality);
    if (image.zip_compression) spec.attribute("compression", "zip");
    auto out = OIIO::ImageOutput::create(path);
    if (!out) {
        error = OIIO::geterror();
        return false;
    }
    if (!out->open(path, spec)) {
        error = out->geterror();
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
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) {
        error = OIIO::geterror();
        return false;
    }
    const OIIO::ImageSpec spec = in->spec();
    out.width = spec.width;
    out.height = spec.height;
    out.channels = spec.nchannels;
    out.pixels.assign(size_t(spec.width) * spec.height * spec.nchannels, 0.0f);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, out.pixels.data())) {
        error = in->geterror();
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
