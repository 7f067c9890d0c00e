// sequence.cpp: frame ranges and frame-numbered paths (toonkit/sequence.h).
#include "toonkit/sequence.h"

#include "toonkit/error.h"
#include "toonkit/pipeline.h"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace toonkit {

namespace {

// A whole number from 0 up, all of `text`.
bool parse_frame(const std::string& text, int& out) {
    if (text.empty()) return false;
    const char* end = text.data() + text.size();
    const auto [at, ec] = std::from_chars(text.data(), end, out);
    return ec == std::errc() && at == end && out >= 0;
}

}  // namespace

std::vector<int> FrameRange::frames() const {
    std::vector<int> out;
    out.reserve(size());
    for (int f = first; f <= last; f += step) {
        out.push_back(f);
        if (last - f < step) break;  // no overflow past INT_MAX
    }
    return out;
}

FrameRange parse_frame_range(const std::string& text, const std::string& place) {
    const auto bad = [&](const std::string& why) -> FrameRange {
        throw Error(located("", place, "'" + text + "' " + why + " (expected N, A-B or A-B:STEP, e.g. 1-240:2)"));
    };
    FrameRange range;
    std::string frames = text;
    if (const size_t colon = text.find(':'); colon != std::string::npos) {
        frames = text.substr(0, colon);
        if (!parse_frame(text.substr(colon + 1), range.step) || range.step == 0)
            return bad("has a step that is not a whole number from 1 up");
    }
    const size_t dash = frames.find('-');
    if (dash == std::string::npos) {
        if (!parse_frame(frames, range.first)) return bad("is not a frame number from 0 up");
        range.last = range.first;
    } else if (!parse_frame(frames.substr(0, dash), range.first) || !parse_frame(frames.substr(dash + 1), range.last)) {
        return bad("has a frame that is not a whole number from 0 up");
    }
    if (range.last < range.first) return bad("ends before it starts");
    return range;
}

bool has_frame_number(const std::string& pattern) { return pattern.find('#') != std::string::npos; }

std::string frame_path(const std::string& pattern, int frame) {
    const size_t end = pattern.rfind('#');
    if (end == std::string::npos) return pattern;
    size_t begin = end;
    while (begin > 0 && pattern[begin - 1] == '#') --begin;
    char number[32];
    std::snprintf(number, sizeof number, "%0*d", int(end - begin + 1), frame);
    return pattern.substr(0, begin) + number + pattern.substr(end + 1);
}

}  // namespace toonkit

namespace toonkit {

Shot::Shot(const Scene& scene, std::vector<const Animation*> animations, double fps, RenderOptions options)
    : m_posed(scene), m_animations(std::move(animations)), m_fps(fps), m_options(std::move(options)) {
    if (!(fps > 0.0) || !std::isfinite(fps))
        throw Error(located(scene.source, "shot", "fps must be a positive number of frames a second"));
    m_motion = m_options.extra_groups.count("motion") != 0;
    m_options.motion = nullptr;
}

void Shot::pose(int number) {
    if (m_posed_at == number) return;
    pose_scene(m_posed, m_animations, frame_seconds(number, m_fps));
    m_posed_at = number;
}

const ScenePose& Shot::pose_of(int number) {
    if (auto found = m_poses.find(number); found != m_poses.end()) return found->second;
    pose(number);
    const float aspect = float(m_options.width) / float(m_options.height);
    const Camera camera = choose_camera(m_posed, m_options.camera, aspect);
    return m_poses.emplace(number, capture_pose(m_posed, camera)).first->second;
}

Frame Shot::render(int number, const Style& style, Registry& registry) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    Clock::time_point pose_done = t0;
    // The frame's stats start with the posing (skins, morphs, the normals
    // of what they moved), the frames beside it included.
    auto with_pose_time = [&](Frame frame) {
        const double ms = std::chrono::duration<double, std::milli>(pose_done - t0).count();
        frame.stats.stage_ms.insert(frame.stats.stage_ms.begin(), {"pose", ms});
        return frame;
    };
    if (!m_motion) {
        pose(number);
        pose_done = Clock::now();
        return with_pose_time(toonkit::render(m_posed, style, m_options, registry));
    }
    // What a later frame of a forward run can still use: this frame's pose
    // and the next one's.
    for (auto it = m_poses.begin(); it != m_poses.end();)
        it = it->first < number - 1 || it->first > number + 1 ? m_poses.erase(it) : std::next(it);
    FrameMotion motion;
    motion.previous = pose_of(number - 1);
    motion.next = pose_of(number + 1);
    pose_of(number);  // kept for the next frame's motion.previous
    pose(number);
    pose_done = Clock::now();
    RenderOptions options = m_options;
    options.motion = &motion;
    return with_pose_time(toonkit::render(m_posed, style, options, registry));
}

}  // namespace toonkit
