// toonkit/sequence.h: shots, frame by frame. Frame ranges as the command line
// takes them and output paths with the frame number in them, both as
// Blender writes them (docs/design.md, "Contracts of the second wave").
#pragma once

#include <string>
#include <vector>

namespace toonkit {

// Frames first, first + step, ... up to last (inclusive), Blender's numbers.
struct FrameRange {
    int first = 1, last = 1, step = 1;

    // The frames in order.
    std::vector<int> frames() const;
    size_t size() const { return size_t((last - first) / step + 1); }
};

// "7", "1-240" or "1-240:3". Frames are whole numbers from 0 up; the step is
// positive. Throws toonkit::Error naming `place` (the flag or the key).
FrameRange parse_frame_range(const std::string& text, const std::string& place);

// `pattern` with its last run of '#' replaced by `frame`, zero-padded to the
// run's length ("out/f_####.png", 7 -> "out/f_0007.png"); a longer number
// is written whole.
std::string frame_path(const std::string& pattern, int frame);
// Whether `pattern` has a '#' for frame_path to replace.
bool has_frame_number(const std::string& pattern);

}  // namespace toonkit
