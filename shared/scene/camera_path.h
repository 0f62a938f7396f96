#pragma once
// Camera paths: one camera per frame, the input of every benchmark run (docs/algorithms.md 7: the
// dissertation measures frame-by-frame over a 1,200-frame walkthrough of the power plant).
//
// A path comes either from the scene (walkthroughPath, so every scene has one) or from a file.
//
// File format (JSON, UTF-8), version 1:
//
//   {"format": "tessera-camera-path", "version": 1,
//    "frames": [{"position": [x, y, z], "target": [x, y, z], "up": [x, y, z],
//                "fov": degrees, "near": n},
//               ...]}
//
//   position  the eye, world space (Y-up, the scene's units)
//   target    the point looked at; not the same point as position
//   up        any vector not parallel to target - position (need not be unit length)
//   fov       vertical field of view in degrees, in (0, 180)
//   near      optional, > 0: the near plane of the reversed-Z projection. Frames without it
//             get one near plane chosen from the distance scale of the file's positions and
//             targets, as walkthroughPath chooses it from the scene's size.
//
// Frames are numbered from 0 in error messages. Every number must be finite as a float; no
// other fields are allowed (a misspelt "near" is an error, not a default). At least one frame.

#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

#include "scene/camera.h"
#include "scene/scene.h"

namespace tessera {

struct CameraPath {
    std::vector<Camera> frames;  // never empty

    // The camera of frame `frame`; longer runs loop the path: frames[frame % size].
    const Camera& at(uint64_t frame) const;
};

inline constexpr uint32_t kWalkthroughFrames = 1200;

// A closed fly-through of `scene`, `frames` cameras long (frames >= 1; the smoothness promises
// hold for a few hundred frames and more). Frame 0 is defaultCamera(bounds, aspect); then, as
// fractions of the loop (frames of the default 1200):
//   0    - 0.27  overview: half an orbit about the whole site, closing in (0 - 324)
//   0.27 - 0.44  a spiral descent towards the densest cluster of triangles: the densest 3x3
//                block of a coarse grid over the ground plane, of object centres weighted by
//                triangle count (324 - 528)
//   0.44 - 0.60  close-up: a low fly-by round the cluster, from its emptiest side, looking at it
//                off-centre so that the crowd sits on one side of the screen (528 - 720)
//   0.60 - 0.66  turning from the fly-by into the way through (720 - 792)
//   0.66 - 0.82  the way through the scene: a straight line, low and inside the bounds, looking
//                ahead with much of the scene behind the eye; of 16 ways and 3 heights, the one
//                with the most triangles along it and the least of it inside objects' bounds
//                (792 - 984)
//   0.82 - 1     a climb out that leads back into frame 0 (984 - 1200)
// Keys are joined by a closed C1 spline over the eye, the view direction (yaw, pitch) and the
// view distance, so consecutive frames (the last and the first too) differ by a small step:
// over 1200 frames the eye moves at most about 1.5% of the scene's size a frame (of the
// overview's distance, where a narrow screen puts the overview further out). The eye stays a
// little above the ground (bounds.min.y), the view never points within 10 degrees of straight
// up or down (up is +Y throughout), fov is 60 degrees, and near is that of defaultCamera
// (capped at 1% of the scene's size, which only very small scenes reach). Deterministic: the
// same scene and arguments give the same bits (on one build and platform).
//
// Precondition: aspect > 0; scene.bounds and every object's world_bounds are finite
// (validateScene). A scene without bounds (no objects, or only empty ones) is walked through
// as if it were the box [-1, 1]^3; objects with empty bounds or no triangles do not count
// towards the cluster.
CameraPath walkthroughPath(const SceneView& scene, float aspect, uint32_t frames = kWalkthroughFrames);

// `count` cameras evenly spaced along the full walkthrough: what benchmarks measure when the
// whole path would take too long.
CameraPath sampledWalkthrough(const SceneView& scene, float aspect, uint64_t count);

// The near plane every frame of a path gets for a scene of diagonal `size`: defaultCamera's
// rule, capped at 1% of the size (walkthrough.cpp; camera_path.cpp for files without "near").
float pathNearPlane(float size);

// Reads a path in the format above. Throws InputError "FILE: problem" on anything else: a
// missing file, a directory or FIFO, bad JSON, a wrong format or version, a missing or
// mistyped field, a non-finite number, position == target, up zero or parallel to the view
// direction, fov outside (0, 180), near <= 0, no frames.
CameraPath loadCameraPath(const std::filesystem::path& file);
// The same for a file's text; errors name `name` where they would name the file.
CameraPath parseCameraPath(std::string_view text, const std::filesystem::path& name);

// Writes `path` (non-empty, every camera valid as above) in the format above, one frame per
// line; floats are written so that loadCameraPath gives back exactly the same bits. Throws
// InputError "FILE: cannot write ..." if the file cannot be created or written.
void saveCameraPath(const CameraPath& path, const std::filesystem::path& file);

}  // namespace tessera
