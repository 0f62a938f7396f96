#include "plant/deterministic_fp.h"  // first: see there

#include "plant/part_meshes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <span>

namespace tessera {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kPipeRingSpacing = 0.5f;    // rings along pipes keep triangles from getting long and thin
constexpr float kVesselRingSpacing = 0.4f;  // roughly one ring per shell plate course
constexpr float kRailRadius = 0.024f;
constexpr float kRailHeight = 1.1f;

// sin and cos from a fixed polynomial instead of libm: libm implementations differ in the last
// bit between platforms, and the meshes must be bit-identical everywhere. Returns (sin, cos).
glm::vec2 sinCos(double angle)
{
    double quadrant = std::floor(angle / (kPi / 2.0) + 0.5);
    double x = angle - quadrant * (kPi / 2.0);  // |x| <= pi/4
    double x2 = x * x;
    double s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 *
                   (1.0 - x2 / 110.0 * (1.0 - x2 / 156.0))))));
    double c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 *
                   (1.0 - x2 / 90.0 * (1.0 - x2 / 132.0 * (1.0 - x2 / 182.0))))));
    switch (static_cast<int>(quadrant) & 3) {
    case 0: return {static_cast<float>(s), static_cast<float>(c)};
    case 1: return {static_cast<float>(c), static_cast<float>(-s)};
    case 2: return {static_cast<float>(-s), static_cast<float>(-c)};
    default: return {static_cast<float>(-c), static_cast<float>(s)};
    }
}

// (cos, sin) of the angles 2*pi*i/segments.
std::vector<glm::vec2> circle(int segments)
{
    std::vector<glm::vec2> points(segments);
    for (int i = 0; i < segments; ++i) {
        glm::vec2 sc = sinCos(2.0 * kPi * i / segments);
        points[i] = {sc.y, sc.x};
    }
    return points;
}

int pipeSegments(float radius)
{
    if (radius <= 0.06f) return 12;
    if (radius <= 0.12f) return 16;
    if (radius <= 0.2f) return 20;
    if (radius <= 0.3f) return 24;
    return 32;
}

// Big shells get more segments so facets stay about the same size on screen.
int vesselSegments(float radius)
{
    int segments = static_cast<int>(std::lround(64.0f * std::sqrt(radius) / 8.0f)) * 8;
    return std::clamp(segments, 32, 256);
}

int piecesAlong(float length, float spacing) { return std::max(1, static_cast<int>(std::lround(length / spacing))); }

// Rigid frame at `origin` whose local Y runs along `axis`.
glm::mat4 frameAlong(glm::vec3 origin, glm::vec3 axis)
{
    glm::vec3 y = glm::normalize(axis);
    glm::vec3 helper = std::abs(y.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    glm::vec3 x = glm::normalize(glm::cross(y, helper));
    glm::vec3 z = glm::cross(x, y);
    return glm::mat4(glm::vec4(x, 0), glm::vec4(y, 0), glm::vec4(z, 0), glm::vec4(origin, 1));
}

glm::mat4 translation(glm::vec3 t)
{
    glm::mat4 m(1.0f);
    m[3] = glm::vec4(t, 1.0f);
    return m;
}

// Turns lathe profiles (which revolve about Y) to revolve about Z: Y -> Z, Z -> -Y.
glm::mat4 yToZ(glm::vec3 origin = glm::vec3(0.0f))
{
    return glm::mat4(glm::vec4(1, 0, 0, 0), glm::vec4(0, 0, 1, 0), glm::vec4(0, -1, 0, 0), glm::vec4(origin, 1));
}

// One smooth run of a lathe profile: points in the (radius, height) half plane, walked so the
// outside of the surface lies to the right.
using Strip = std::vector<glm::vec2>;

// `pieces` equal steps from a to b, both ends included.
Strip line(glm::vec2 a, glm::vec2 b, int pieces)
{
    Strip strip;
    for (int i = 0; i <= pieces; ++i) {
        float t = static_cast<float>(i) / static_cast<float>(pieces);
        strip.push_back(a + (b - a) * t);
    }
    return strip;
}

// Points on the ellipse centre + (rr cos a, ry sin a) for a from a0 to a1.
Strip ellipseArc(glm::vec2 centre, float rr, float ry, double a0, double a1, int pieces)
{
    Strip strip;
    for (int i = 0; i <= pieces; ++i) {
        glm::vec2 sc = sinCos(a0 + (a1 - a0) * i / pieces);
        float r = centre.x + rr * sc.y;
        strip.push_back({std::abs(r) < 1e-6f ? 0.0f : r, centre.y + ry * sc.x});  // exact poles
    }
    return strip;
}

void appendStrip(Strip& strip, const Strip& more)
{
    strip.insert(strip.end(), more.begin() + 1, more.end());
}

// A closed cylinder about Y as lathe strips.
std::vector<Strip> cylinderStrips(float radius, float y0, float y1, int rings, bool cap_bottom, bool cap_top)
{
    std::vector<Strip> strips;
    if (cap_bottom) strips.push_back({{0.0f, y0}, {radius, y0}});
    strips.push_back(line({radius, y0}, {radius, y1}, rings));
    if (cap_top) strips.push_back({{radius, y1}, {0.0f, y1}});
    return strips;
}

glm::vec2 edgeNormal(glm::vec2 a, glm::vec2 b)
{
    glm::vec2 t = b - a;
    return glm::normalize(glm::vec2(t.y, -t.x));
}

// Appends primitives to a PartMesh, each placed by the current rigid transform.
class MeshBuilder {
public:
    explicit MeshBuilder(PartMesh& mesh) : mesh_(mesh) {}

    void setPlacement(const glm::mat4& placement) { placement_ = placement; }
    const glm::mat4& placement() const { return placement_; }

    uint32_t vertex(glm::vec3 position, glm::vec3 normal)
    {
        glm::vec3 p(placement_ * glm::vec4(position, 1.0f));
        glm::vec3 n = glm::normalize(glm::mat3(placement_) * normal);
        mesh_.vertices.push_back({p, n});
        return static_cast<uint32_t>(mesh_.vertices.size() - 1);
    }
    void triangle(uint32_t a, uint32_t b, uint32_t c) { mesh_.indices.insert(mesh_.indices.end(), {a, b, c}); }
    void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d)
    {
        triangle(a, b, c);
        triangle(a, c, d);
    }

    // Revolves the strips about Y; strips meet at hard edges, points within one are smooth.
    void lathe(std::span<const Strip> strips, int segments)
    {
        std::vector<glm::vec2> ring = circle(segments);
        for (const Strip& strip : strips) {
            uint32_t previous = 0;
            for (size_t p = 0; p < strip.size(); ++p) {
                glm::vec2 n = profileNormal(strip, p);
                uint32_t first = static_cast<uint32_t>(mesh_.vertices.size());
                for (const glm::vec2& cs : ring)
                    vertex({strip[p].x * cs.x, strip[p].y, strip[p].x * cs.y}, {n.x * cs.x, n.y, n.x * cs.y});
                if (p > 0) connectRings(previous, first, segments, strip[p - 1].x == 0.0f, strip[p].x == 0.0f);
                previous = first;
            }
        }
    }
    void lathe(std::initializer_list<Strip> strips, int segments) { lathe(std::span<const Strip>(strips.begin(), strips.size()), segments); }

    // Box from lo to hi; `faces` selects -X, +X, -Y, +Y, -Z, +Z by bits 0..5.
    void box(glm::vec3 lo, glm::vec3 hi, unsigned faces = 0x3f)
    {
        for (int axis = 0; axis < 3; ++axis) {
            for (int side = 0; side < 2; ++side) {
                if (!(faces & (1u << (axis * 2 + side)))) continue;
                int u = (axis + 1) % 3, v = (axis + 2) % 3;
                if (side == 0) std::swap(u, v);  // keeps u x v = the outward normal
                glm::vec3 normal(0.0f);
                normal[axis] = side ? 1.0f : -1.0f;
                auto corner = [&](int su, int sv) {
                    glm::vec3 p;
                    p[axis] = side ? hi[axis] : lo[axis];
                    p[u] = su ? hi[u] : lo[u];
                    p[v] = sv ? hi[v] : lo[v];
                    return vertex(p, normal);
                };
                uint32_t a = corner(0, 0), b = corner(1, 0), c = corner(1, 1), d = corner(0, 1);
                quad(a, b, c, d);
            }
        }
    }

    // Tube of `radius` swept along an arc: starts at the origin heading +Z and bends about the
    // centre (bend_radius, 0, 0) through `angle`. Closed loops wrap; open ones may get end discs.
    void torus(float radius, float bend_radius, double angle, int tube_segments, int sweep_segments, bool closed, bool caps)
    {
        std::vector<glm::vec2> ring = circle(tube_segments);
        int rings = closed ? sweep_segments : sweep_segments + 1;
        uint32_t base = static_cast<uint32_t>(mesh_.vertices.size());
        for (int j = 0; j < rings; ++j) {
            glm::vec2 sc = sinCos(angle * j / sweep_segments);
            glm::vec3 centre(bend_radius - bend_radius * sc.y, 0.0f, bend_radius * sc.x);
            glm::vec3 out(-sc.y, 0.0f, sc.x);
            for (const glm::vec2& cs : ring) {
                glm::vec3 n = out * cs.x + glm::vec3(0, cs.y, 0);
                vertex(centre + radius * n, n);
            }
        }
        auto at = [&](int j, int k) { return base + static_cast<uint32_t>((j % rings) * tube_segments + k % tube_segments); };
        for (int j = 0; j < sweep_segments; ++j)
            for (int k = 0; k < tube_segments; ++k) quad(at(j, k), at(j + 1, k), at(j + 1, k + 1), at(j, k + 1));
        if (closed || !caps) return;
        for (int end = 0; end < 2; ++end) {
            glm::vec2 sc = sinCos(end ? angle : 0.0);
            glm::vec3 centre(bend_radius - bend_radius * sc.y, 0.0f, bend_radius * sc.x);
            glm::vec3 out(-sc.y, 0.0f, sc.x);
            glm::vec3 normal = glm::vec3(sc.x, 0.0f, sc.y) * (end ? 1.0f : -1.0f);
            uint32_t hub = vertex(centre, normal);
            uint32_t first = static_cast<uint32_t>(mesh_.vertices.size());
            for (const glm::vec2& cs : ring) vertex(centre + radius * (out * cs.x + glm::vec3(0, cs.y, 0)), normal);
            for (int k = 0; k < tube_segments; ++k) {
                uint32_t a = first + static_cast<uint32_t>(k), b = first + static_cast<uint32_t>((k + 1) % tube_segments);
                if (end) triangle(hub, b, a);
                else triangle(hub, a, b);
            }
        }
    }

    // A full ring of tube centred on `centre`, lying in the local XZ plane.
    void ring(glm::vec3 centre, float radius, float tube_radius, int tube_segments, int sweep_segments)
    {
        glm::mat4 saved = placement_;
        placement_ = saved * translation(centre - glm::vec3(radius, 0, 0));
        torus(tube_radius, radius, 2.0 * kPi, tube_segments, sweep_segments, true, false);
        placement_ = saved;
    }

    // Extrudes a counter-clockwise outline in XY along +Z from 0 to `length`; `cap_triangles`
    // triangulate the outline (counter-clockwise, indices into it). Every outline corner is hard.
    void extrusion(std::span<const glm::vec2> outline, std::span<const uint32_t> cap_triangles, float length, int segments)
    {
        size_t m = outline.size();
        for (size_t e = 0; e < m; ++e) {
            glm::vec2 a = outline[e], b = outline[(e + 1) % m];
            glm::vec3 n(edgeNormal(a, b), 0.0f);
            uint32_t base = static_cast<uint32_t>(mesh_.vertices.size());
            for (int j = 0; j <= segments; ++j) {
                float z = length * (static_cast<float>(j) / static_cast<float>(segments));
                vertex({a, z}, n);
                vertex({b, z}, n);
            }
            for (uint32_t j = 0; j < static_cast<uint32_t>(segments); ++j)
                quad(base + 2 * j, base + 2 * j + 1, base + 2 * j + 3, base + 2 * j + 2);
        }
        uint32_t start = static_cast<uint32_t>(mesh_.vertices.size());
        for (const glm::vec2& p : outline) vertex({p, 0.0f}, {0, 0, -1});
        uint32_t end = static_cast<uint32_t>(mesh_.vertices.size());
        for (const glm::vec2& p : outline) vertex({p, length}, {0, 0, 1});
        for (size_t t = 0; t + 2 < cap_triangles.size(); t += 3) {
            triangle(end + cap_triangles[t], end + cap_triangles[t + 1], end + cap_triangles[t + 2]);
            triangle(start + cap_triangles[t], start + cap_triangles[t + 2], start + cap_triangles[t + 1]);
        }
    }

    // Closed round bar from a to b.
    void tube(glm::vec3 a, glm::vec3 b, float radius, int segments, int rings = 1)
    {
        glm::mat4 saved = placement_;
        placement_ = saved * frameAlong(a, b - a);
        std::vector<Strip> strips = cylinderStrips(radius, 0.0f, glm::length(b - a), rings, true, true);
        lathe(strips, segments);
        placement_ = saved;
    }

    // A box whose local frame is placed by `frame` (for parts not aligned with the axes).
    void boxIn(const glm::mat4& frame, glm::vec3 lo, glm::vec3 hi, unsigned faces = 0x3f)
    {
        glm::mat4 saved = placement_;
        placement_ = saved * frame;
        box(lo, hi, faces);
        placement_ = saved;
    }

private:
    static glm::vec2 profileNormal(const Strip& strip, size_t p)
    {
        glm::vec2 n(0.0f);
        if (p > 0) n += edgeNormal(strip[p - 1], strip[p]);
        if (p + 1 < strip.size()) n += edgeNormal(strip[p], strip[p + 1]);
        if (strip[p].x == 0.0f) return {0.0f, n.y >= 0.0f ? 1.0f : -1.0f};  // a pole faces along the axis
        return glm::normalize(n);
    }

    // Joins two rings; a ring on the axis is a pole, joined by a fan so no triangle degenerates.
    void connectRings(uint32_t a, uint32_t b, int segments, bool a_pole, bool b_pole)
    {
        if (a_pole && b_pole) return;
        for (int i = 0; i < segments; ++i) {
            uint32_t i0 = static_cast<uint32_t>(i), i1 = static_cast<uint32_t>((i + 1) % segments);
            if (!b_pole) triangle(a + i0, b + i0, b + i1);
            if (!a_pole) triangle(a + i0, b + i1, a + i1);
        }
    }

    PartMesh& mesh_;
    glm::mat4 placement_{1.0f};
};

}  // namespace

float flangeRadius(float pipe_radius) { return 1.6f * pipe_radius + 0.04f; }
float flangeThickness(float pipe_radius) { return 0.03f + 0.15f * pipe_radius; }

PartMesh makePipeSpool(float radius, float length, bool flange_start, bool flange_end)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    b.setPlacement(yToZ());
    float rf = flangeRadius(radius), tf = flangeThickness(radius);
    float z0 = flange_start ? tf : 0.0f, z1 = flange_end ? length - tf : length;
    std::vector<Strip> strips;
    if (flange_start) {
        strips.push_back({{0.0f, 0.0f}, {rf, 0.0f}});
        strips.push_back({{rf, 0.0f}, {rf, tf}});
        strips.push_back({{rf, tf}, {radius, tf}});
    } else {
        strips.push_back({{0.0f, 0.0f}, {radius, 0.0f}});
    }
    strips.push_back(line({radius, z0}, {radius, z1}, piecesAlong(z1 - z0, kPipeRingSpacing)));
    if (flange_end) {
        strips.push_back({{radius, z1}, {rf, z1}});
        strips.push_back({{rf, z1}, {rf, length}});
        strips.push_back({{rf, length}, {0.0f, length}});
    } else {
        strips.push_back({{radius, length}, {0.0f, length}});
    }
    b.lathe(strips, pipeSegments(radius));
    return mesh;
}

PartMesh makeElbow(float radius, float bend_radius, float angle_degrees)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int segments = pipeSegments(radius);
    int sweep = std::max(2, static_cast<int>(std::lround(angle_degrees / 90.0f * static_cast<float>(segments / 2 + 2))));
    b.torus(radius, bend_radius, angle_degrees * kPi / 180.0, segments, sweep, false, true);
    return mesh;
}

namespace {

// Flanged body along +Z with a bulge in the middle; the common part of every valve.
void valveBody(MeshBuilder& b, float r, float length)
{
    float rf = flangeRadius(r), tf = flangeThickness(r);
    float neck = 1.1f * r, bulge = 1.5f * r + 0.02f;
    Strip body;
    for (int i = 0; i <= 8; ++i) {
        float t = static_cast<float>(i) / 8.0f;
        float swell = (i == 0 || i == 8) ? 0.0f : sinCos(kPi * i / 8.0).x;
        body.push_back({neck + (bulge - neck) * swell, tf + (length - 2.0f * tf) * t});
    }
    b.setPlacement(yToZ());
    b.lathe({{{0.0f, 0.0f}, {rf, 0.0f}}, {{rf, 0.0f}, {rf, tf}}, {{rf, tf}, {neck, tf}}, body,
             {{neck, length - tf}, {rf, length - tf}}, {{rf, length - tf}, {rf, length}}, {{rf, length}, {0.0f, length}}},
            pipeSegments(rf));
}

}  // namespace

PartMesh makeValve(float pipe_radius, float length, ValveStyle style)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    float r = pipe_radius;
    valveBody(b, r, length);

    // Bonnet with its flange, then the stem, as one lathe about the vertical through the middle.
    float bonnet = 0.8f * r + 0.01f, bonnet_flange = 1.2f * r + 0.03f, stem = 0.012f + 0.1f * r;
    float bonnet_top = 2.8f * r + 0.1f, stem_top = bonnet_top + 0.25f + 2.0f * r;
    b.setPlacement(translation({0.0f, 0.0f, length * 0.5f}));
    b.lathe({{{0.0f, 0.0f}, {bonnet, 0.0f}}, line({bonnet, 0.0f}, {bonnet, bonnet_top - 0.04f}, 2),
             {{bonnet, bonnet_top - 0.04f}, {bonnet_flange, bonnet_top - 0.04f}},
             {{bonnet_flange, bonnet_top - 0.04f}, {bonnet_flange, bonnet_top}}, {{bonnet_flange, bonnet_top}, {stem, bonnet_top}},
             line({stem, bonnet_top}, {stem, stem_top}, 2), {{stem, stem_top}, {0.0f, stem_top}}},
            16);

    if (style == ValveStyle::Gate) {
        // Hand wheel: rim, hub and three spokes.
        float wheel = std::max(0.12f, 1.1f * flangeRadius(r)), bar = 0.01f + 0.03f * r;
        float y = stem_top - 0.06f;
        b.ring({0.0f, y, 0.0f}, wheel, bar, 8, 24);
        b.lathe(cylinderStrips(2.5f * stem, y - 0.03f, y + 0.03f, 1, true, true), 12);
        for (int i = 0; i < 3; ++i) {
            glm::vec2 sc = sinCos(2.0 * kPi * i / 3.0);
            b.tube({0.0f, y, 0.0f}, {wheel * sc.y, y, wheel * sc.x}, bar * 0.7f, 6);
        }
    } else {
        // Diaphragm actuator on a two-post yoke.
        float actuator = 2.0f * flangeRadius(r) + 0.05f, height = 0.45f * actuator;
        float base = stem_top;
        float post = 0.7f * bonnet_flange;
        b.tube({post, bonnet_top, 0.0f}, {post, base, 0.0f}, 0.012f + 0.05f * r, 8);
        b.tube({-post, bonnet_top, 0.0f}, {-post, base, 0.0f}, 0.012f + 0.05f * r, 8);
        Strip lower = line({0.0f, base}, {actuator, base + 0.4f * height}, 3);
        Strip upper = line({actuator, base + 0.6f * height}, {0.0f, base + height}, 3);
        b.lathe({lower, {{actuator, base + 0.4f * height}, {actuator, base + 0.6f * height}}, upper}, 32);
    }
    return mesh;
}

PartMesh makePump(float pipe_radius)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    float r = pipe_radius, rf = flangeRadius(r), tf = flangeThickness(r);
    float axis = kPumpSuction.y;

    b.box({-0.35f, 0.0f, -2.0f}, {0.35f, 0.12f, 0.45f});   // base plate
    b.box({-0.2f, 0.12f, -0.2f}, {0.2f, 0.45f, 0.2f});     // casing pedestal
    b.box({-0.25f, 0.12f, -1.85f}, {0.25f, 0.5f, -1.05f}); // motor feet
    b.box({-0.15f, 0.62f, -0.95f}, {0.15f, 0.9f, -0.7f});  // coupling guard
    b.box({-0.1f, 1.0f, -1.5f}, {0.1f, 1.15f, -1.25f});    // terminal box

    // Volute casing and suction nozzle, revolved about the shaft (Z) at the shaft height.
    b.setPlacement(yToZ({0.0f, axis, 0.0f}));
    Strip casing{{0.3f, -0.2f}, {0.36f, -0.15f}, {0.38f, 0.0f}, {0.36f, 0.15f}, {0.3f, 0.2f}};
    b.lathe({{{0.0f, -0.2f}, {0.3f, -0.2f}}, casing, {{0.3f, 0.2f}, {r, 0.2f}},
             line({r, 0.2f}, {r, kPumpSuction.z - tf}, 2), {{r, kPumpSuction.z - tf}, {rf, kPumpSuction.z - tf}},
             {{rf, kPumpSuction.z - tf}, {rf, kPumpSuction.z}}, {{rf, kPumpSuction.z}, {0.0f, kPumpSuction.z}}},
            32);
    // Bearing housing and motor with its fan cowl.
    b.lathe(cylinderStrips(0.11f, 0.2f - 0.9f, -0.2f, 2, true, true), 16);
    b.lathe({{{0.0f, -1.95f}, {0.26f, -1.95f}}, line({0.26f, -1.95f}, {0.26f, -1.75f}, 1), {{0.26f, -1.75f}, {0.3f, -1.75f}},
             line({0.3f, -1.75f}, {0.3f, -0.95f}, 8), {{0.3f, -0.95f}, {0.0f, -0.95f}}},
            32);

    // Discharge nozzle straight up out of the casing.
    b.setPlacement(glm::mat4(1.0f));
    float top = kPumpDischarge.y;
    b.lathe({{{0.0f, axis + 0.15f}, {r, axis + 0.15f}}, line({r, axis + 0.15f}, {r, top - tf}, 2),
             {{r, top - tf}, {rf, top - tf}}, {{rf, top - tf}, {rf, top}}, {{rf, top}, {0.0f, top}}},
            pipeSegments(r));
    return mesh;
}

PartMesh makeVerticalVessel(float radius, float height, Roof roof)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int segments = vesselSegments(radius);
    Strip shell = line({radius, 0.0f}, {radius, height}, piecesAlong(height, kVesselRingSpacing));
    std::vector<Strip> strips{{{0.0f, 0.0f}, {radius, 0.0f}}};
    switch (roof) {
    case Roof::Dome:
        // The 2:1 head meets the shell tangentially, so it continues the same smooth strip.
        appendStrip(shell, ellipseArc({0.0f, height}, radius, radius * 0.5f, 0.0, kPi / 2, std::max(4, segments / 8)));
        strips.push_back(shell);
        break;
    case Roof::Cone:
        strips.push_back(shell);
        strips.push_back(line({radius, height}, {0.0f, height + radius * 0.2f}, std::max(2, segments / 16)));
        break;
    case Roof::Flat:
        strips.push_back(shell);
        strips.push_back({{radius, height}, {0.0f, height}});
        break;
    }
    b.lathe(strips, segments);
    return mesh;
}

PartMesh makeHorizontalVessel(float radius, float length, bool channel)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int segments = vesselSegments(radius);
    float axis = radius + kSaddleHeight, half = length * 0.5f;
    Strip shell = ellipseArc({0.0f, -half}, radius, radius * 0.5f, -kPi / 2, 0.0, std::max(4, segments / 8));
    appendStrip(shell, line({radius, -half}, {radius, half}, piecesAlong(length, kVesselRingSpacing)));
    appendStrip(shell, ellipseArc({0.0f, half}, radius, radius * 0.5f, 0.0, kPi / 2, std::max(4, segments / 8)));
    b.setPlacement(yToZ({0.0f, axis, 0.0f}));
    b.lathe({shell}, segments);
    if (channel) {
        // A pair of body flanges where the channel bolts on; the inner faces hide inside the shell.
        float z = half - 0.6f * radius, rf = 1.12f * radius, inner = 0.98f * radius, t = 0.08f + 0.02f * radius;
        for (float z0 : {z - t, z + 0.005f}) {
            b.lathe({{{inner, z0}, {rf, z0}}, {{rf, z0}, {rf, z0 + t}}, {{rf, z0 + t}, {inner, z0 + t}}, {{inner, z0 + t}, {inner, z0}}},
                    segments);
        }
    }
    b.setPlacement(glm::mat4(1.0f));
    for (float z : {-0.3f * length, 0.3f * length})
        b.box({-0.8f * radius, 0.0f, z - 0.15f}, {0.8f * radius, axis - 0.6f * radius, z + 0.15f});
    return mesh;
}

PartMesh makeSphereTank(float radius)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int segments = vesselSegments(radius);
    float centre = radius + kSphereLegHeight;
    b.lathe({ellipseArc({0.0f, centre}, radius, radius, -kPi / 2, kPi / 2, segments / 2)}, segments);

    // Legs tangent to the equator, with X bracing below the shell.
    // 4k+2 legs leave the axes (where the generator runs the outlet pipe) free.
    int legs = 4 * std::max(1, static_cast<int>(std::lround(radius * 0.3f))) + 2;
    float leg = 0.15f + 0.015f * radius;
    std::vector<glm::vec3> feet;
    for (int i = 0; i < legs; ++i) {
        glm::vec2 sc = sinCos(2.0 * kPi * i / legs);
        feet.push_back({radius * sc.y, 0.0f, radius * sc.x});
    }
    for (const glm::vec3& foot : feet) b.tube(foot, foot + glm::vec3(0.0f, centre, 0.0f), leg, 12, 4);
    float low = 0.3f, high = 1.2f;  // below the outlet pipe
    for (int i = 0; i < legs; ++i) {
        glm::vec3 a = feet[i], c = feet[(i + 1) % legs];
        b.tube(a + glm::vec3(0, low, 0), c + glm::vec3(0, high, 0), 0.05f, 8);
        b.tube(c + glm::vec3(0, low, 0), a + glm::vec3(0, high, 0), 0.05f, 8);
    }
    return mesh;
}

PartMesh makeIBeam(float depth, float width, float length)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    float h = depth * 0.5f, w = width * 0.5f;
    float tf = 0.08f * depth, tw = std::max(0.006f, 0.05f * depth) * 0.5f;
    std::array<glm::vec2, 12> outline{{{-w, -h}, {w, -h}, {w, -h + tf}, {tw, -h + tf}, {tw, h - tf}, {w, h - tf},
                                       {w, h}, {-w, h}, {-w, h - tf}, {-tw, h - tf}, {-tw, -h + tf}, {-w, -h + tf}}};
    // Bottom flange, web, top flange; the web corners lie on the flanges' inner edges.
    constexpr std::array<uint32_t, 30> caps{0, 1, 2, 0, 2, 3, 0, 3, 10, 0, 10, 11, 10, 3, 4, 10, 4, 9,
                                            6, 7, 8, 6, 8, 9, 6, 9, 4, 6, 4, 5};
    b.extrusion(outline, caps, length, piecesAlong(length, 1.5f));
    return mesh;
}

PartMesh makeTube(float radius, float length)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    b.tube({0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, length}, radius, radius < 0.05f ? 8 : 12, piecesAlong(length, 1.0f));
    return mesh;
}

PartMesh makeBox(glm::vec3 min, glm::vec3 max)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    b.box(min, max);
    return mesh;
}

PartMesh makeGrating(float width, float length)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    constexpr float kDepth = 0.03f, kFrame = 0.01f, kBar = 0.005f, kPitch = 0.1f;
    b.box({0.0f, -kDepth, 0.0f}, {kFrame, 0.0f, length});
    b.box({width - kFrame, -kDepth, 0.0f}, {width, 0.0f, length});
    b.box({kFrame, -kDepth, 0.0f}, {width - kFrame, 0.0f, kFrame}, 0x3c);
    b.box({kFrame, -kDepth, length - kFrame}, {width - kFrame, 0.0f, length}, 0x3c);
    // Bearing bars: their ends butt against the frame, so they need no end faces.
    int bars = piecesAlong(length, kPitch);
    for (int i = 1; i < bars; ++i) {
        float z = length * (static_cast<float>(i) / static_cast<float>(bars));
        b.box({kFrame, -kDepth, z - kBar * 0.5f}, {width - kFrame, 0.0f, z + kBar * 0.5f}, 0x3c);
    }
    return mesh;
}

PartMesh makeRailing(float length)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int bays = std::max(1, static_cast<int>(std::ceil(length / 1.5f)));
    // Posts sit just inside the ends so neighbouring sections do not overlap.
    for (int i = 0; i <= bays; ++i) {
        float x = 0.03f + (length - 0.06f) * (static_cast<float>(i) / static_cast<float>(bays));
        b.tube({x, 0.0f, 0.0f}, {x, kRailHeight, 0.0f}, kRailRadius, 8);
    }
    for (float y : {kRailHeight - kRailRadius, kRailHeight * 0.5f})
        b.tube({0.0f, y, 0.0f}, {length, y, 0.0f}, kRailRadius, 8, piecesAlong(length, 1.5f));
    b.box({0.0f, 0.0f, -0.005f}, {length, 0.1f, 0.005f});
    return mesh;
}

PartMesh makeStairFlight(float rise, float going, float width)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    int risers = std::max(2, static_cast<int>(std::lround(rise / 0.2f)));
    float tread = going / static_cast<float>(risers - 1), half = width * 0.5f;
    for (int k = 1; k < risers; ++k) {
        float y = rise * (static_cast<float>(k) / static_cast<float>(risers));
        float z0 = tread * static_cast<float>(k - 1);
        b.box({-half + 0.012f, y - 0.03f, z0}, {half - 0.012f, y, z0 + tread});
        b.box({-half + 0.012f, y - 0.05f, z0}, {half - 0.012f, y - 0.03f, z0 + 0.03f});  // nosing
    }
    // Stringers along the slope: local frame X across, Y perpendicular to the slope, Z up it.
    float slope = std::sqrt(rise * rise + going * going);
    glm::vec3 along(0.0f, rise / slope, going / slope), up(0.0f, going / slope, -rise / slope);
    for (float x : {-half, half}) {
        glm::mat4 frame(glm::vec4(1, 0, 0, 0), glm::vec4(up, 0), glm::vec4(along, 0), glm::vec4(x, 0, 0, 1));
        b.boxIn(frame, {-0.006f, -0.05f, 0.0f}, {0.006f, 0.2f, slope});
        for (float y : {1.0f, 0.55f})
            b.tube({x, y, 0.0f}, {x, y + rise, going}, kRailRadius, 8, piecesAlong(slope, 1.5f));
        for (float t : {0.05f, 0.5f, 0.95f}) {
            glm::vec3 foot(x, rise * t + 0.15f, going * t);
            b.tube(foot, foot + glm::vec3(0.0f, 0.85f, 0.0f), kRailRadius, 8);
        }
    }
    return mesh;
}

PartMesh makeLadder(float height)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    float top = height + 1.0f;  // stiles run on above the landing as hand holds
    b.box({-0.255f, 0.0f, -0.006f}, {-0.195f, top, 0.006f});
    b.box({0.195f, 0.0f, -0.006f}, {0.255f, top, 0.006f});
    for (float y = 0.3f; y <= height + 1e-3f; y += 0.3f) b.tube({-0.195f, y, 0.0f}, {0.195f, y, 0.0f}, 0.012f, 6);
    if (height < 3.0f) return mesh;
    // Safety cage: half hoops and vertical bars from 2.4 m up.
    constexpr float kCage = 0.36f;
    for (float y = 2.4f; y <= top + 1e-3f; y += 0.9f) {
        b.setPlacement(translation({-kCage, y, 0.0f}));
        b.torus(0.01f, kCage, kPi, 6, 12, false, true);
    }
    b.setPlacement(glm::mat4(1.0f));
    for (int i = 1; i <= 5; ++i) {
        glm::vec2 sc = sinCos(kPi * i / 6.0);
        glm::vec3 p(-kCage * sc.y, 0.0f, kCage * sc.x);
        b.box({p.x - 0.02f, 2.4f, p.z - 0.004f}, {p.x + 0.02f, top, p.z + 0.004f});
    }
    return mesh;
}

PartMesh makeRingPlatform(float inner_radius, float width)
{
    PartMesh mesh;
    MeshBuilder b(mesh);
    float ri = inner_radius, ro = inner_radius + width;
    int segments = vesselSegments(ro);
    b.lathe({{{ri, -0.05f}, {ro, -0.05f}}, {{ro, -0.05f}, {ro, 0.0f}}, {{ro, 0.0f}, {ri, 0.0f}}, {{ri, 0.0f}, {ri, -0.05f}}},
            segments);
    float toe = ro - 0.01f;
    b.lathe({{{ro, 0.0f}, {ro, 0.1f}}, {{ro, 0.1f}, {toe, 0.1f}}, {{toe, 0.1f}, {toe, 0.0f}}}, segments);
    float rail = ro - 0.005f;
    b.ring({0.0f, kRailHeight - kRailRadius, 0.0f}, rail, kRailRadius, 6, segments);
    b.ring({0.0f, kRailHeight * 0.5f, 0.0f}, rail, kRailRadius, 6, segments);
    int posts = std::max(4, static_cast<int>(std::lround(2.0 * kPi * rail / 1.5)));
    for (int i = 0; i < posts; ++i) {
        glm::vec2 sc = sinCos(2.0 * kPi * (i + 0.5) / posts);
        glm::vec3 p(rail * sc.y, 0.0f, rail * sc.x);
        b.tube(p, p + glm::vec3(0.0f, kRailHeight, 0.0f), kRailRadius, 6);
    }
    return mesh;
}

}  // namespace tessera
