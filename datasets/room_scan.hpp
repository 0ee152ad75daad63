// room_scan: a furnished, coloured room seen by a Kinect-like depth camera on an arm that turns
// about a vertical axis (docs/protocols.md A; papers/000). The parts tests and benchmarks need.
#pragma once

#include <memory>

#include "core/params.hpp"
#include "datasets/depth_camera.hpp"
#include "datasets/raycast.hpp"
#include "datasets/scene.hpp"

namespace pcb {

struct RoomWorld {
    Scene scene;
    std::unique_ptr<RayCaster> caster;
};

/// The room of these generator params (layout from `layout_seed` only), built once per process.
std::shared_ptr<const RoomWorld> room_world(const Params& p);
/// T_world_camera of view i: view 0 turned by i·step_deg about the arm's vertical axis.
Pose room_view_pose(const Params& p, int view);
/// The depth camera of these params.
DepthCameraModel room_camera(const Params& p);

}  // namespace pcb
