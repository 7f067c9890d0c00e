// motion.cpp: a posed scene's state kept for the motion of the frames beside
// it (toonkit/motion.h).
#include "toonkit/motion.h"

#include "toonkit/animation.h"
#include "toonkit/error.h"

namespace toonkit {

ScenePose capture_pose(const Scene& posed, const Camera& camera) {
    ScenePose pose;
    pose.camera = camera;
    pose.object_to_world.reserve(posed.instances.size());
    for (const Instance& instance : posed.instances) pose.object_to_world.push_back(instance.object_to_world);
    pose.positions.resize(posed.meshes.size());
    // Only what posing moves is copied: a static mesh is the same at every
    // time, and copying a large one per frame would cost more than the frame.
    if (posed.rig)
        for (const MeshDeformer& d : posed.rig->deformers)
            if (d.mesh < posed.meshes.size())
                pose.positions[d.mesh].assign(posed.meshes[d.mesh].positions.begin(), posed.meshes[d.mesh].positions.end());
    return pose;
}

void check_pose(const Scene& scene, const ScenePose& pose, const char* which) {
    const std::string place = std::string("motion: the ") + which + " frame's pose";
    if (pose.object_to_world.size() != scene.instances.size())
        throw Error(located(scene.source, place, "has " + std::to_string(pose.object_to_world.size()) +
                                                     " instance transforms for the scene's " +
                                                     std::to_string(scene.instances.size()) + " instances"));
    if (pose.positions.size() != scene.meshes.size())
        throw Error(located(scene.source, place, "has " + std::to_string(pose.positions.size()) +
                                                     " mesh entries for the scene's " +
                                                     std::to_string(scene.meshes.size()) + " meshes"));
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const size_t n = pose.positions[m].size();
        if (n != 0 && n != scene.meshes[m].positions.size())
            throw Error(located(scene.source, place, "has " + std::to_string(n) + " positions for mesh '" +
                                                         scene.meshes[m].name + "', which has " +
                                                         std::to_string(scene.meshes[m].positions.size()) +
                                                         " vertices"));
    }
}

}  // namespace toonkit
