// toonkit/sequence.h: shots, frame by frame. Frame ranges as the command line
// takes them and output paths with the frame number in them, both as
// Blender writes them (docs/design.md, "Contracts of the second wave").
#pragma once

#include "toonkit/animation.h"
#include "toonkit/motion.h"
#include "toonkit/pipeline.h"
#include "toonkit/scene.h"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace toonkit {

class Registry;
struct Style;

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

// A shot's frames rendered one at a time from one working copy of the scene,
// posed at each frame's time (frame_seconds). When the render asks for the
// motion group (RenderOptions::extra_groups), the frames before and after
// are posed too and their poses handed to the render (FrameMotion); a pose is
// kept for the next frame that needs it, so a run of consecutive frames
// poses each frame about twice, not three times. The command line's
// `render --frames` and Python's toonkit.render_sequence are this.
class Shot {
public:
    // `animations` as shot_animations gives them (empty: the rest pose).
    Shot(const Scene& scene, std::vector<const Animation*> animations, double fps, RenderOptions options);

    // Frame `number` (Blender's): posed, rendered. Throws toonkit::Error.
    Frame render(int number, const Style& style, Registry& registry);
    // The working copy, posed at the frame last rendered.
    const Scene& posed() const { return m_posed; }
    bool computes_motion() const { return m_motion; }

private:
    void pose(int number);
    const ScenePose& pose_of(int number);

    Scene m_posed;
    std::vector<const Animation*> m_animations;
    double m_fps;
    RenderOptions m_options;
    bool m_motion = false;
    std::optional<int> m_posed_at;     // the frame m_posed holds
    std::map<int, ScenePose> m_poses;  // captured poses of recent frames
};

}  // namespace toonkit
