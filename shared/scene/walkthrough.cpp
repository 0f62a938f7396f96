#include "scene/camera_path.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace tessera {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kDegree = kPi / 180.0f;
constexpr float kMaxPitch = 80.0f * kDegree;  // up stays +Y: never near the view direction


// ---------------------------------------------------------------------------------------------
// The walkthrough. Ours: the dissertation gives its 1,200-frame path only as FPS plots. Keys
// placed from the scene's bounds, its densest cluster and its open ways, joined by a closed C1
// spline (Catmull-Rom, but monotone in the eye's height).

// What the spline interpolates: the eye, and the view as (yaw about +Y from +Z towards +X,
// pitch above the horizon, log of the distance to the target). Interpolating angles rather
// than targets keeps every frame valid: the target is never the eye, never straight above it.
struct Pose {
    glm::vec3 eye{0.0f};
    glm::vec3 view{0.0f};
};

struct Key {
    float time = 0.0f;  // fraction of the loop, increasing from 0
    Pose pose;
};

glm::vec3 direction(float yaw, float pitch)
{
    return {std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw)};
}

// The horizontal angle of `v` in the yaw convention, and the point at `angle` around `centre`.
float angleOf(glm::vec3 v) { return std::atan2(v.x, v.z); }
glm::vec3 around(glm::vec3 centre, float angle, float radius, float y)
{
    return {centre.x + radius * std::sin(angle), y, centre.z + radius * std::cos(angle)};
}

float wrapAngle(float a) { return a - 2.0f * kPi * std::round(a / (2.0f * kPi)); }

Pose looking(glm::vec3 eye, float yaw, float pitch, float distance)
{
    return {eye, {yaw, std::clamp(pitch, -kMaxPitch, kMaxPitch), std::log(distance)}};
}

Pose lookAt(glm::vec3 eye, glm::vec3 target)
{
    glm::vec3 d = target - eye;
    float distance = std::max(glm::length(d), std::numeric_limits<float>::min());
    return looking(eye, angleOf(d), std::atan2(d.y, std::hypot(d.x, d.z)), distance);
}

struct Site {
    Aabb bounds;
    glm::vec3 centre{0.0f};
    float size = 1.0f;     // diagonal, > 0
    float radius = 1.0f;   // horizontal half-diagonal, at least a tenth of size
    float ground = 0.0f;   // bounds.min.y
    float height = 0.0f;   // extent in y, may be 0
    float floor_y = 0.0f;  // the eye stays above this
};

Site siteOf(const SceneView& scene)
{
    Site site;
    site.bounds = scene.bounds;
    if (site.bounds.empty())
        for (const Object& object : scene.objects) site.bounds.extend(object.world_bounds);
    if (site.bounds.empty()) site.bounds = {glm::vec3(-1.0f), glm::vec3(1.0f)};
    glm::vec3 extent = site.bounds.size();
    site.centre = site.bounds.center();
    site.size = std::max(site.bounds.diagonal(), 2e-3f);  // as defaultCamera's radius floor
    site.radius = std::max(0.5f * std::hypot(extent.x, extent.z), 0.1f * site.size);
    site.ground = site.bounds.min.y;
    site.height = extent.y;
    site.floor_y = site.ground + 0.002f * site.size + 0.01f * site.height;
    return site;
}

// Triangles per cell of a coarse grid over the ground plane, by object centre.
struct Grid {
    glm::vec2 origin{0.0f};  // xz corner of cell (0, 0)
    float cell = 1.0f;
    int nx = 1, nz = 1;
    std::vector<double> weight;

    // The cell under `p`, or the nearest one; clamped before the cast, which far away would overflow.
    glm::ivec2 cellOf(glm::vec3 p) const
    {
        return {static_cast<int>(std::clamp(std::floor((p.x - origin.x) / cell), 0.0f, static_cast<float>(nx - 1))),
                static_cast<int>(std::clamp(std::floor((p.z - origin.y) / cell), 0.0f, static_cast<float>(nz - 1)))};
    }
    glm::vec3 centreOf(int x, int z) const
    {
        return {origin.x + (static_cast<float>(x) + 0.5f) * cell, 0.0f, origin.y + (static_cast<float>(z) + 0.5f) * cell};
    }
    double at(int x, int z) const { return weight[static_cast<size_t>(z * nx + x)]; }
};

constexpr float kGridCells = 16.0f;  // along the longer side

Grid triangleGrid(const SceneView& scene, const Site& site)
{
    Grid grid;
    glm::vec3 extent = site.bounds.size();
    grid.cell = std::max(std::max(extent.x, extent.z) / kGridCells, 1e-3f * site.size);
    grid.origin = {site.bounds.min.x, site.bounds.min.z};
    grid.nx = std::clamp(static_cast<int>(std::ceil(extent.x / grid.cell)), 1, 64);
    grid.nz = std::clamp(static_cast<int>(std::ceil(extent.z / grid.cell)), 1, 64);
    grid.weight.assign(static_cast<size_t>(grid.nx * grid.nz), 0.0);
    for (const Object& object : scene.objects) {
        if (object.world_bounds.empty() || object.mesh >= scene.meshes.size()) continue;
        glm::ivec2 c = grid.cellOf(object.world_bounds.center());
        grid.weight[static_cast<size_t>(c.y * grid.nx + c.x)] += scene.meshes[object.mesh].triangleCount();
    }
    return grid;
}

struct Cluster {
    glm::vec3 centre{0.0f};  // triangle-weighted mean of its objects' centres
    float radius = 1.0f;     // triangle-weighted horizontal spread of its objects, > 0
    float height = 0.0f;     // triangle-weighted mean top of its objects above the ground
};

// The densest 3x3 block of grid cells and the objects whose centres fall in it.
Cluster densestCluster(const SceneView& scene, const Site& site, const Grid& grid)
{
    int best_x = 0, best_z = 0;
    double best = 0.0;
    for (int z = 0; z < grid.nz; ++z) {
        for (int x = 0; x < grid.nx; ++x) {
            double sum = 0.0;
            for (int dz = std::max(z - 1, 0); dz <= std::min(z + 1, grid.nz - 1); ++dz)
                for (int dx = std::max(x - 1, 0); dx <= std::min(x + 1, grid.nx - 1); ++dx) sum += grid.at(dx, dz);
            if (sum > best) {
                best = sum;
                best_x = x;
                best_z = z;
            }
        }
    }
    Cluster cluster;
    if (best <= 0.0) {  // no triangles anywhere: the middle of the site
        cluster.centre = site.centre;
        cluster.radius = 0.25f * site.radius;
        cluster.height = 0.5f * site.height;
        return cluster;
    }
    // Two passes in double: the centre, then the spread around it.
    glm::dvec3 sum_centre(0.0);
    double sum_weight = 0.0, sum_top = 0.0;
    auto inBlock = [&](const Object& object) {
        if (object.world_bounds.empty() || object.mesh >= scene.meshes.size()) return 0.0;
        glm::ivec2 c = grid.cellOf(object.world_bounds.center());
        if (std::abs(c.x - best_x) > 1 || std::abs(c.y - best_z) > 1) return 0.0;
        return static_cast<double>(scene.meshes[object.mesh].triangleCount());
    };
    for (const Object& object : scene.objects) {
        double w = inBlock(object);
        sum_centre += w * glm::dvec3(object.world_bounds.center());
        sum_top += w * static_cast<double>(object.world_bounds.max.y - site.ground);
        sum_weight += w;
    }
    cluster.centre = glm::vec3(sum_centre / sum_weight);
    cluster.height = static_cast<float>(sum_top / sum_weight);
    double spread = 0.0;
    for (const Object& object : scene.objects) {
        double w = inBlock(object);
        if (w == 0.0) continue;
        glm::dvec3 offset = glm::dvec3(object.world_bounds.center()) - glm::dvec3(cluster.centre);
        glm::dvec3 half = 0.5 * glm::dvec3(object.world_bounds.size());
        spread += w * (offset.x * offset.x + offset.z * offset.z + half.x * half.x + half.z * half.z);
    }
    cluster.radius = std::clamp(static_cast<float>(std::sqrt(spread / sum_weight)), 0.01f * site.size, 0.4f * site.size);
    return cluster;
}

// Triangles of the grid cells whose centres lie within `radius` of `p` (horizontally).
double crowdNear(const Grid& grid, glm::vec3 p, float radius)
{
    double sum = 0.0;
    for (int z = 0; z < grid.nz; ++z) {
        for (int x = 0; x < grid.nx; ++x) {
            glm::vec3 c = grid.centreOf(x, z);
            if (std::hypot(c.x - p.x, c.z - p.z) <= radius) sum += grid.at(x, z);
        }
    }
    return sum;
}

// Triangles of the grid cells near the segment from `p` along `u` (horizontal), but for those
// within `skip_radius` of `skip`.
double crowdAlong(const Grid& grid, glm::vec3 p, glm::vec3 u, float length, glm::vec3 skip, float skip_radius)
{
    double sum = 0.0;
    for (int z = 0; z < grid.nz; ++z) {
        for (int x = 0; x < grid.nx; ++x) {
            glm::vec3 c = grid.centreOf(x, z);
            if (std::hypot(c.x - skip.x, c.z - skip.z) <= skip_radius) continue;
            float along = std::clamp((c.x - p.x) * u.x + (c.z - p.z) * u.z, 0.0f, length);
            if (std::hypot(c.x - p.x - along * u.x, c.z - p.z - along * u.z) <= 1.5f * grid.cell) sum += grid.at(x, z);
        }
    }
    return sum;
}

// The objects whose bounds overlap each grid cell, to ask quickly whether a point is inside one.
class Occupancy {
public:
    Occupancy(const SceneView& scene, const Grid& grid) : scene_(scene), grid_(grid), cells_(grid.weight.size())
    {
        for (size_t i = 0; i < scene.objects.size(); ++i) {
            const Aabb& b = scene.objects[i].world_bounds;
            if (b.empty()) continue;
            glm::ivec2 lo = grid.cellOf(b.min), hi = grid.cellOf(b.max);
            for (int z = lo.y; z <= hi.y; ++z)
                for (int x = lo.x; x <= hi.x; ++x) cells_[static_cast<size_t>(z * grid.nx + x)].push_back(i);
        }
    }

    bool inside(glm::vec3 p) const
    {
        glm::ivec2 c = grid_.cellOf(p);
        for (size_t i : cells_[static_cast<size_t>(c.y * grid_.nx + c.x)]) {
            const Aabb& b = scene_.objects[i].world_bounds;
            if (glm::all(glm::greaterThanEqual(p, b.min)) && glm::all(glm::lessThanEqual(p, b.max))) return true;
        }
        return false;
    }

    // The share of the segment from `p` along `u` that lies inside objects' bounds.
    double blockedShare(glm::vec3 p, glm::vec3 u, float length) const
    {
        constexpr int kSamples = 48;
        int blocked = 0;
        for (int i = 0; i <= kSamples; ++i) blocked += inside(p + u * (length * static_cast<float>(i) / kSamples)) ? 1 : 0;
        return static_cast<double>(blocked) / (kSamples + 1);
    }

private:
    const SceneView& scene_;
    const Grid& grid_;
    std::vector<std::vector<size_t>> cells_;
};

// How far a horizontal ray from `p` (inside `box`) along `u` runs before it leaves `box`.
float exitDistance(glm::vec3 p, glm::vec3 u, const Aabb& box)
{
    float t = std::numeric_limits<float>::max();
    for (int axis : {0, 2}) {
        if (u[axis] > 1e-6f) t = std::min(t, (box.max[axis] - p[axis]) / u[axis]);
        if (u[axis] < -1e-6f) t = std::min(t, (box.min[axis] - p[axis]) / u[axis]);
    }
    return std::max(t, 0.0f);
}

std::vector<Key> walkthroughKeys(const SceneView& scene, const Site& site, const Camera& overview, float aspect)
{
    Grid grid = triangleGrid(scene, site);
    Cluster cluster = densestCluster(scene, site, grid);
    glm::vec3 c = cluster.centre;
    float rc = cluster.radius;
    std::vector<Key> keys;
    auto add = [&keys](float time, Pose pose) { keys.push_back({time, pose}); };

    // Overview: frame 0 is the default camera; half an orbit about its target, closing in.
    glm::vec3 from_target = overview.eye - overview.target;
    float d0 = glm::length(from_target);
    float orbit0 = angleOf(from_target);
    float elevation0 = std::asin(std::clamp(from_target.y / d0, -1.0f, 1.0f));
    add(0.0f, lookAt(overview.eye, overview.target));
    auto orbit = [&](float time, float turn, float distance, float elevation, float towards_cluster) {
        glm::vec3 target = glm::mix(overview.target, c, towards_cluster);
        glm::vec3 offset = direction(orbit0 + turn, elevation) * distance;  // target -> eye
        glm::vec3 eye = target + offset;
        eye.y = std::max(eye.y, site.floor_y);
        add(time, lookAt(eye, target));
    };
    orbit(0.09f, 60.0f * kDegree, 0.92f * d0, elevation0 + 3.0f * kDegree, 0.0f);
    orbit(0.18f, 120.0f * kDegree, 0.82f * d0, elevation0 + 6.0f * kDegree, 0.1f);
    orbit(0.27f, 180.0f * kDegree, 0.70f * d0, elevation0 + 8.0f * kDegree, 0.3f);
    glm::vec3 orbit_end = keys.back().pose.eye;

    // The close-up approaches the cluster from its emptiest side (of eight), so that the crowd
    // fills one part of the screen and sparse ground the rest; ties go to the side nearest the
    // orbit's end, which keeps the descent short.
    float start = angleOf(orbit_end - c);
    float approach = start;
    double emptiest = std::numeric_limits<double>::max();
    for (int i = 0; i < 8; ++i) {
        float a = start + static_cast<float>((i + 1) / 2 * (i % 2 ? 1 : -1)) * 45.0f * kDegree;
        double crowd = crowdNear(grid, around(c, a, 2.0f * rc, 0.0f), rc);
        if (crowd < emptiest) {
            emptiest = crowd;
            approach = a;
        }
    }
    // Off-centre: the view turns this far from the cluster (ahead, along the fly-by), which
    // puts the cluster's centre about 60% of the way to the screen's edge.
    float half_fov_x = std::atan(std::tan(30.0f * kDegree) * aspect);
    float off_centre = 0.6f * half_fov_x;
    float eye_height = std::max({0.5f * cluster.height, 0.15f * rc, 1.5f * (site.floor_y - site.ground)});
    auto closeUp = [&](float time, float angle, float radius, float height, float turn) {
        glm::vec3 eye = around(c, angle, radius, std::max(site.ground + height, site.floor_y));
        glm::vec3 to_cluster = c - eye;
        float pitch = std::clamp(std::atan2(to_cluster.y, radius), -30.0f * kDegree, 15.0f * kDegree);
        add(time, looking(eye, angleOf(to_cluster) - turn, pitch, radius));
    };

    // Descent: a spiral from the orbit's end to the start of the fly-by.
    float fly_from = approach - 40.0f * kDegree, fly_radius = 2.2f * rc;
    float end_radius = std::max(std::hypot(orbit_end.x - c.x, orbit_end.z - c.z), fly_radius);
    float end_height = std::max(orbit_end.y - site.ground, eye_height);
    closeUp(0.36f, start + 0.5f * wrapAngle(fly_from - start), std::sqrt(end_radius * fly_radius),
            std::sqrt(end_height * eye_height), 0.5f * off_centre);

    // The fly-by: low past the cluster on an arc around it, closest in the middle.
    closeUp(0.44f, fly_from, fly_radius, eye_height, off_centre);
    closeUp(0.52f, approach, 1.6f * rc, 0.7f * eye_height, off_centre);
    closeUp(0.60f, approach + 40.0f * kDegree, fly_radius, eye_height, off_centre);
    glm::vec3 fly_end = keys.back().pose.eye;

    // Through the scene: low and inside the bounds, in a straight line, looking ahead. Starts a
    // little ahead of the fly-by's end, pulled into the site. Of 16 ways and three heights it
    // takes the one with the most triangles along the way (the cluster just seen apart) and
    // the least of the way inside objects' bounds (a tank is not flown through if there is a
    // road); ties go to the way towards the centre. It stops well short of the far side:
    // looking out over the edge of the site would show nothing.
    Aabb inner = site.bounds;
    glm::vec3 inset = 0.08f * site.bounds.size();
    inner.min += inset;
    inner.max -= inset;
    glm::vec3 motion = direction(approach + 40.0f * kDegree + 0.5f * kPi, 0.0f);  // the fly-by's heading
    glm::vec3 through_start = glm::clamp(fly_end + motion * (0.5f * rc), inner.min, inner.max);
    glm::vec3 to_centre = site.centre - through_start;
    float centre_way = std::hypot(to_centre.x, to_centre.z) > 0.25f * site.radius ? angleOf(to_centre) : angleOf(motion);
    Occupancy occupancy(scene, grid);
    float low = 1.5f * (site.floor_y - site.ground);
    std::array<float, 3> heights = {std::max({0.35f * site.height, 0.02f * site.radius, low}),
                                    std::max({0.2f * site.height, 0.015f * site.radius, low}),
                                    std::max({0.5f * site.height, 0.03f * site.radius, low})};
    glm::vec3 u(0.0f);
    float length = 0.0f;
    double best_route = -1.0;
    for (int i = 0; i < 16; ++i) {
        float way = centre_way + static_cast<float>((i + 1) / 2 * (i % 2 ? 1 : -1)) * 22.5f * kDegree;
        glm::vec3 w = direction(way, 0.0f);
        float l = std::clamp(0.7f * exitDistance(through_start, w, inner), 0.5f * site.radius, 1.6f * site.radius);
        double crowd = crowdAlong(grid, through_start, w, 1.3f * l, c, 1.5f * rc);
        for (float height : heights) {
            glm::vec3 from(through_start.x, site.ground + height, through_start.z);
            double open = 1.0 - occupancy.blockedShare(from, w, l);
            double route = crowd * open * open;
            if (route > best_route) {
                best_route = route;
                u = w;
                length = l;
                through_start.y = from.y;
            }
        }
    }
    for (int i = 0; i < 3; ++i) {
        glm::vec3 eye = through_start + u * (length * 0.5f * static_cast<float>(i));
        add(0.66f + 0.08f * static_cast<float>(i), looking(eye, angleOf(u), -6.0f * kDegree, 0.2f * length));
    }

    // Climb out straight ahead, so that the spline leaves the line only once above what was
    // checked to be open, turning back towards the middle; the spline then closes on frame 0.
    glm::vec3 climb = keys.back().pose.eye + u * (0.25f * length);
    climb.y = glm::mix(keys.back().pose.eye.y, overview.eye.y, 0.6f);
    add(0.91f, lookAt(climb, glm::mix(site.centre, overview.target, 0.5f)));

    // Unwrap yaw so that each key turns the short way from the one before.
    for (size_t k = 1; k < keys.size(); ++k)
        keys[k].pose.view.x = keys[k - 1].pose.view.x + wrapAngle(keys[k].pose.view.x - keys[k - 1].pose.view.x);
    return keys;
}

// The slope at a key from the secant slopes either side, h apart. Catmull-Rom's (the central
// difference) for all channels but the eye's height, which would overshoot where keys are
// unevenly spaced: a steep climb after a level run dips the eye into what it flies over. The
// height gets the slope of a monotone cubic instead (Fritsch and Carlson 1980, with the weighted
// harmonic mean of Fritsch and Butland 1984, as MATLAB's pchip), which is 0 at a local extremum
// and never leaves the range of the two keys. Monotone slopes everywhere would stop the camera
// at every key where any coordinate turns, as it does round an orbit.
float slope(float before, float after, float h_before, float h_after, bool monotone)
{
    if (!monotone) return (before * h_before + after * h_after) / (h_before + h_after);
    if (before * after <= 0.0f) return 0.0f;
    float w_before = 2.0f * h_after + h_before, w_after = h_after + 2.0f * h_before;
    return (w_before + w_after) / (w_before / before + w_after / after);
}

// The closed C1 spline through `keys` at loop time `t` in [0, 1). Key n (one past the last) is
// key 0 again, a whole number of turns further round in yaw.
Pose evaluateLoop(const std::vector<Key>& keys, float t)
{
    const auto n = static_cast<ptrdiff_t>(keys.size());
    float last_yaw = keys.back().pose.view.x, first_yaw = keys.front().pose.view.x;
    float turns = last_yaw + wrapAngle(first_yaw - last_yaw) - first_yaw;  // yaw drift over one loop
    auto key = [&](ptrdiff_t i, float& time) {
        ptrdiff_t loops = (i >= 0 ? i : i - n + 1) / n;
        const Key& k = keys[static_cast<size_t>(i - loops * n)];
        time = k.time + static_cast<float>(loops);
        Pose pose = k.pose;
        pose.view.x += turns * static_cast<float>(loops);
        return pose;
    };
    ptrdiff_t segment = 0;
    while (segment + 1 < n && keys[static_cast<size_t>(segment + 1)].time <= t) ++segment;
    float t_prev, t0, t1, t_next;
    Pose p_prev = key(segment - 1, t_prev), p0 = key(segment, t0), p1 = key(segment + 1, t1), p_next = key(segment + 2, t_next);
    float h = t1 - t0;
    float s = (t - t0) / h;
    float s2 = s * s, s3 = s2 * s;
    float h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    auto hermite = [&](glm::vec3 Pose::*field) {
        glm::vec3 result;
        for (int c = 0; c < 3; ++c) {
            float before = ((p0.*field)[c] - (p_prev.*field)[c]) / (t0 - t_prev);
            float across = ((p1.*field)[c] - (p0.*field)[c]) / h;
            float after = ((p_next.*field)[c] - (p1.*field)[c]) / (t_next - t1);
            bool monotone = field == &Pose::eye && c == 1;
            float m0 = slope(before, across, t0 - t_prev, h, monotone);
            float m1 = slope(across, after, h, t_next - t1, monotone);
            result[c] = h00 * (p0.*field)[c] + h10 * h * m0 + h01 * (p1.*field)[c] + h11 * h * m1;
        }
        return result;
    };
    return {hermite(&Pose::eye), hermite(&Pose::view)};
}

}  // namespace

CameraPath walkthroughPath(const SceneView& whole, float aspect, uint32_t frames)
{
    assert(frames >= 1 && aspect > 0.0f);
    // The path follows what the scene is made of; far-field proxies only stand in for it.
    SceneView scene = whole;
    scene.objects = whole.placedObjects();
    Site site = siteOf(scene);
    Camera overview = defaultCamera(site.bounds, aspect);
    float near_plane = pathNearPlane(site.size);
    std::vector<Key> keys = walkthroughKeys(scene, site, overview, aspect);
    CameraPath path;
    path.frames.reserve(frames);
    for (uint32_t f = 0; f < frames; ++f) {
        Pose pose = evaluateLoop(keys, static_cast<float>(f) / static_cast<float>(frames));
        Camera camera;
        camera.eye = pose.eye;
        camera.eye.y = std::max(camera.eye.y, site.floor_y);
        // The target far enough ahead to survive float rounding at the eye's coordinates.
        float reach = 1e-4f * std::max({std::abs(camera.eye.x), std::abs(camera.eye.y), std::abs(camera.eye.z), site.size});
        float distance = std::max(std::exp(pose.view.z), reach);
        camera.target = camera.eye + distance * direction(pose.view.x, std::clamp(pose.view.y, -kMaxPitch, kMaxPitch));
        camera.near_plane = near_plane;
        path.frames.push_back(camera);
    }
    path.frames[0] = overview;  // exactly, not through the spline's rounding
    path.frames[0].near_plane = near_plane;
    return path;
}

CameraPath sampledWalkthrough(const SceneView& scene, float aspect, uint64_t count)
{
    CameraPath full = walkthroughPath(scene, aspect);
    CameraPath sampled;
    for (uint64_t i = 0; i < count; ++i) sampled.frames.push_back(full.at(i * full.frames.size() / count));
    return sampled;
}

}  // namespace tessera
