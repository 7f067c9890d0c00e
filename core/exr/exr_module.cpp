// exr_module.cpp: toonkit_exr.so, every call into OpenEXR, loaded by
// image_io.cpp the first time an EXR is written (core/src/io/exr_module.h
// says why).
#include "io/exr_module.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <exception>
#include <mutex>
#include <thread>

namespace toonkit::exr_module {
namespace {

// Each channel read in place through its strides: nothing is interleaved or
// copied first, and OpenEXR compresses 16 scanlines at a time.
bool write(const std::string& path, int width, int height, const std::vector<Channel>& channels,
           std::string& error) {
    // OpenEXR compresses line blocks on its global thread pool, which has no
    // threads until it is given some (OpenImageIO, the previous writer, sets
    // it the same way); without them ZIP runs on this thread alone.
    static std::once_flag threads_set;
    std::call_once(threads_set, [] { Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency()))); });
    try {
        Imf::Header header(width, height);
        header.compression() = Imf::ZIP_COMPRESSION;
        Imf::FrameBuffer frame_buffer;
        for (const Channel& c : channels) {
            header.channels().insert(c.name, Imf::Channel(Imf::FLOAT));
            frame_buffer.insert(c.name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(c.base)),
                                                   c.x_stride, c.y_stride));
        }
        Imf::OutputFile file(path.c_str(), header);
        file.setFrameBuffer(frame_buffer);
        file.writePixels(height);
        return true;
    } catch (const std::exception& e) {
        error = e.what();
        return false;
    }
}

const Functions kFunctions{kVersion, &write};

}  // namespace
}  // namespace toonkit::exr_module

extern "C" __attribute__((visibility("default"))) const toonkit::exr_module::Functions* toonkit_exr_module() {
    return &toonkit::exr_module::kFunctions;
}
