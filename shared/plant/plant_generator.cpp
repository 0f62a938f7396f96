// The procedural plant: a site of process units and tank farms separated by roads.
//
// Each unit is generated in its own local frame from its own random stream, directly into the
// scene, until the triangle budget is reached; then the units are packed into rows (so the site
// is roughly square) and their objects moved into place. Parts are meshes from part_meshes,
// shared through a cache keyed by the part's quantised dimensions.
//
// Pipes live on a 0.25 m grid: equipment nozzles, rack lanes and bend radii are all whole grid
// steps, so every straight length is too and spools of the same class and length share a mesh.

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "plant/part_meshes.h"
#include "plant/plant.h"

namespace tessera {
namespace {

using Grid = glm::ivec3;  // a point on the piping grid, in steps of kStep

constexpr float kStep = 0.25f;          // piping grid, metres
constexpr int kBay = 24;                // structural bay: 6 m in grid steps
constexpr float kBayMetres = 6.0f;
constexpr float kFloorHeight = 5.0f;    // between structure floors
constexpr float kRoad = 12.0f;          // between units
constexpr uint64_t kMinTriangles = 1000;  // below this the budget cannot be met with whole parts

float metres(int steps) { return static_cast<float>(steps) * kStep; }
glm::vec3 metres(Grid g) { return glm::vec3(g) * kStep; }
int steps(float m) { return static_cast<int>(std::lround(m / kStep)); }
int centimetres(float m) { return static_cast<int>(std::lround(m * 100.0f)); }

// ---------------------------------------------------------------------------------------------
// Randomness: splitmix64, fully specified, so a seed gives the same plant on every platform
// (the standard distributions are implementation-defined).

uint64_t mixBits(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

uint64_t splitmix(uint64_t x) { return mixBits(x + 0x9e3779b97f4a7c15ull); }

class Rng {
public:
    explicit Rng(uint64_t seed) : state_(seed) {}

    uint64_t next()
    {
        state_ += 0x9e3779b97f4a7c15ull;
        return mixBits(state_);
    }
    double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    int range(int lo, int hi) { return lo + static_cast<int>(next() % static_cast<uint64_t>(hi - lo + 1)); }
    bool chance(double p) { return unit() < p; }
    template <typename T, size_t N>
    T pick(const std::array<T, N>& options) { return options[next() % N]; }
    template <typename T>
    void shuffle(std::vector<T>& items)
    {
        for (size_t i = items.size(); i > 1; --i) std::swap(items[i - 1], items[next() % i]);
    }

private:
    uint64_t state_;
};

// ---------------------------------------------------------------------------------------------
// Part catalogue: a key names a part by kind and quantised dimensions; equal keys share a mesh.

struct PipeClass {
    float radius;
    int bend;    // elbow bend radius, grid steps
    int valve;   // valve length, grid steps
};
constexpr std::array<PipeClass, 5> kPipeClasses{{{0.05f, 1, 2}, {0.1f, 1, 3}, {0.15f, 2, 4}, {0.25f, 3, 7}, {0.4f, 5, 10}}};

struct BeamProfile {
    float depth, width;
};
enum Beam : int { kColumnSection, kMainBeam, kSecondaryBeam, kLightSection };
constexpr std::array<BeamProfile, 4> kBeams{{{0.36f, 0.3f}, {0.45f, 0.2f}, {0.3f, 0.15f}, {0.2f, 0.12f}}};

enum class Part : uint8_t {
    kSpool,     // a: pipe class, b: length (steps), c: flange bits
    kElbow,     // a: pipe class, b: angle (degrees)
    kValve,     // a: pipe class, b: style
    kPump,      // a: pipe class
    kVessel,    // a: radius (steps), b: height (steps), c: roof
    kDrum,      // a: radius (steps), b: length (steps), c: exchanger channel
    kSphere,    // a: radius (steps)
    kBeam,      // a: profile, b: length (cm)
    kTube,      // a: radius (mm), b: length (cm)
    kBox,       // a, b, c: size x, y, z (cm); standing on y=0, centred in x and z
    kGrating,   // a: width (steps), b: length (steps)
    kRailing,   // a: length (steps)
    kStair,     // a: rise, b: going, c: width (steps)
    kLadder,    // a: height (steps)
    kPlatform,  // a: inner radius, b: width (steps)
};

struct PartKey {
    Part part;
    int32_t a = 0, b = 0, c = 0;
    bool operator==(const PartKey&) const = default;
};

struct PartKeyHash {
    size_t operator()(const PartKey& k) const
    {
        uint64_t h = splitmix(static_cast<uint64_t>(k.part));
        for (int32_t v : {k.a, k.b, k.c}) h = splitmix(h ^ static_cast<uint32_t>(v));
        return static_cast<size_t>(h);
    }
};

PartMesh buildPart(const PartKey& k)
{
    auto grid = [](int32_t v) { return metres(v); };
    auto cm = [](int32_t v) { return static_cast<float>(v) * 0.01f; };
    switch (k.part) {
    case Part::kSpool: return makePipeSpool(kPipeClasses[k.a].radius, grid(k.b), (k.c & 1) != 0, (k.c & 2) != 0);
    case Part::kElbow: return makeElbow(kPipeClasses[k.a].radius, grid(kPipeClasses[k.a].bend), static_cast<float>(k.b));
    case Part::kValve:
        return makeValve(kPipeClasses[k.a].radius, grid(kPipeClasses[k.a].valve), static_cast<ValveStyle>(k.b));
    case Part::kPump: return makePump(kPipeClasses[k.a].radius);
    case Part::kVessel: return makeVerticalVessel(grid(k.a), grid(k.b), static_cast<Roof>(k.c));
    case Part::kDrum: return makeHorizontalVessel(grid(k.a), grid(k.b), k.c != 0);
    case Part::kSphere: return makeSphereTank(grid(k.a));
    case Part::kBeam: return makeIBeam(kBeams[k.a].depth, kBeams[k.a].width, cm(k.b));
    case Part::kTube: return makeTube(static_cast<float>(k.a) * 0.001f, cm(k.b));
    case Part::kBox: return makeBox({-cm(k.a) * 0.5f, 0.0f, -cm(k.c) * 0.5f}, {cm(k.a) * 0.5f, cm(k.b), cm(k.c) * 0.5f});
    case Part::kGrating: return makeGrating(grid(k.a), grid(k.b));
    case Part::kRailing: return makeRailing(grid(k.a));
    case Part::kStair: return makeStairFlight(grid(k.a), grid(k.b), grid(k.c));
    case Part::kLadder: return makeLadder(grid(k.a));
    case Part::kPlatform: return makeRingPlatform(grid(k.a), grid(k.b));
    }
    return {};
}

// Builds each part's mesh once; a mesh enters the scene only when its first object is placed, so
// parts that never fit the budget cost nothing.
class PartCache {
public:
    explicit PartCache(Scene& scene) : scene_(scene) {}

    uint32_t find(const PartKey& key)
    {
        auto [it, inserted] = index_.try_emplace(key, static_cast<uint32_t>(entries_.size()));
        if (inserted) {
            Entry entry;
            entry.pending = std::make_unique<PartMesh>(buildPart(key));
            entry.triangles = entry.pending->triangleCount();
            entries_.push_back(std::move(entry));
        }
        return it->second;
    }
    uint32_t triangles(uint32_t entry) const { return entries_[entry].triangles; }
    uint32_t mesh(uint32_t entry)
    {
        Entry& e = entries_[entry];
        if (e.pending) {
            e.mesh = scene_.addMesh(e.pending->vertices, e.pending->indices);
            e.pending.reset();
        }
        return e.mesh;
    }

private:
    struct Entry {
        std::unique_ptr<PartMesh> pending;
        uint32_t triangles = 0;
        uint32_t mesh = 0;
    };
    Scene& scene_;
    std::unordered_map<PartKey, uint32_t, PartKeyHash> index_;  // lookups only: never iterated
    std::vector<Entry> entries_;
};

// Adds objects until the target is reached; a part that would overshoot the 10% margin is
// skipped, and the smaller parts after it fill the rest.
class Placer {
public:
    Placer(Scene& scene, PartCache& cache, uint64_t target, uint64_t seed)
        : scene_(scene), cache_(cache), target_(target), limit_(target + target / 10), seed_(seed)
    {
    }

    bool full() const { return triangles_ >= target_; }

    void add(const PartKey& key, const glm::mat4& transform, glm::vec3 colour)
    {
        if (full()) return;
        uint32_t entry = cache_.find(key);
        uint32_t count = cache_.triangles(entry);
        if (triangles_ + count > limit_) return;
        triangles_ += count;
        scene_.addObject(cache_.mesh(entry), transform, vary(colour));
    }

private:
    // A little per-object variation, from a hash so that it does not disturb the layout's stream.
    uint32_t vary(glm::vec3 c) const
    {
        uint64_t h = splitmix(seed_ ^ (scene_.objects.size() * 0x2545f4914f6cdd1dull));
        float f = 0.9f + 0.2f * static_cast<float>(h >> 40) / 16777216.0f;
        return packColor(c.r * f, c.g * f, c.b * f);
    }

    Scene& scene_;
    PartCache& cache_;
    uint64_t target_, limit_, seed_;
    uint64_t triangles_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Transforms: rigid, and axis-aligned wherever possible so they are exact.

// Local Z along z_axis and local Y along y_axis (perpendicular unit vectors).
glm::mat4 orient(glm::vec3 origin, glm::vec3 z_axis, glm::vec3 y_axis)
{
    glm::vec3 x_axis = glm::cross(y_axis, z_axis);
    return glm::mat4(glm::vec4(x_axis, 0), glm::vec4(y_axis, 0), glm::vec4(z_axis, 0), glm::vec4(origin, 1));
}

// Rotation by quarter turns about Y: one turn takes local +Z to +X and local +X to -Z.
glm::mat4 turned(glm::vec3 origin, int quarter_turns)
{
    static constexpr std::array<glm::vec3, 4> kZ{{{0, 0, 1}, {1, 0, 0}, {0, 0, -1}, {-1, 0, 0}}};
    return orient(origin, kZ[quarter_turns & 3], {0, 1, 0});
}

glm::mat4 at(glm::vec3 origin) { return turned(origin, 0); }

// Local Z running from a towards b.
glm::mat4 alongSegment(glm::vec3 a, glm::vec3 b)
{
    glm::vec3 z = glm::normalize(b - a);
    glm::vec3 helper = std::abs(z.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    glm::vec3 x = glm::normalize(glm::cross(helper, z));
    return orient(a, z, glm::cross(z, x));
}

// ---------------------------------------------------------------------------------------------
// Colours by part kind; per-object variation comes from the Placer.

constexpr glm::vec3 kConcrete{0.62f, 0.61f, 0.58f};
constexpr glm::vec3 kAsphalt{0.24f, 0.24f, 0.25f};
constexpr glm::vec3 kGratingGrey{0.45f, 0.46f, 0.45f};
constexpr glm::vec3 kSafetyYellow{0.95f, 0.74f, 0.1f};
constexpr glm::vec3 kVesselWhite{0.84f, 0.85f, 0.83f};
constexpr glm::vec3 kTankWhite{0.93f, 0.93f, 0.9f};
constexpr glm::vec3 kPumpBlue{0.15f, 0.32f, 0.62f};
constexpr std::array<glm::vec3, 2> kValveColours{{{0.72f, 0.12f, 0.1f}, {0.2f, 0.35f, 0.7f}}};
constexpr std::array<glm::vec3, 4> kSteelColours{{{0.78f, 0.56f, 0.16f}, {0.52f, 0.23f, 0.16f}, {0.36f, 0.41f, 0.47f}, {0.3f, 0.45f, 0.32f}}};
constexpr std::array<glm::vec3, 7> kServiceColours{{{0.56f, 0.57f, 0.56f}, {0.82f, 0.82f, 0.8f}, {0.22f, 0.5f, 0.28f},
                                                    {0.86f, 0.72f, 0.2f}, {0.46f, 0.31f, 0.18f}, {0.72f, 0.14f, 0.1f},
                                                    {0.4f, 0.58f, 0.78f}}};

// ---------------------------------------------------------------------------------------------
// Unit context: the budget, the unit's random stream and its paint, plus placement helpers.

struct Unit {
    Placer& placer;
    Rng& rng;
    glm::vec3 steel;
    int width = 0, depth = 0;  // footprint, grid steps

    void add(const PartKey& key, const glm::mat4& transform, glm::vec3 colour) { placer.add(key, transform, colour); }
    bool full() const { return placer.full(); }
};

// A box standing on `base` (the centre of its bottom face).
void addBox(Unit& u, glm::vec3 base, glm::vec3 size, glm::vec3 colour)
{
    u.add({Part::kBox, centimetres(size.x), centimetres(size.y), centimetres(size.z)}, at(base), colour);
}

// A column standing on `base`, web along X.
void addColumn(Unit& u, glm::vec3 base, float height, Beam profile, glm::vec3 colour)
{
    u.add({Part::kBeam, profile, centimetres(height)}, orient(base, {0, 1, 0}, {1, 0, 0}), colour);
}

// A horizontal beam whose top flange is at `top`, running from `start` along `dir`.
void addBeam(Unit& u, glm::vec3 start, glm::vec3 dir, float length, float top, Beam profile, glm::vec3 colour)
{
    glm::vec3 origin(start.x, top - kBeams[profile].depth * 0.5f, start.z);
    u.add({Part::kBeam, profile, centimetres(length)}, orient(origin, dir, {0, 1, 0}), colour);
}

void addBrace(Unit& u, glm::vec3 a, glm::vec3 b, glm::vec3 colour)
{
    u.add({Part::kTube, 80, centimetres(glm::length(b - a))}, alongSegment(a, b), colour);
}

// A railing section from `start` running along +X, or along +Z.
void addRailing(Unit& u, glm::vec3 start, int length, bool along_z)
{
    u.add({Part::kRailing, length}, turned(start, along_z ? 3 : 0), kSafetyYellow);
}

// ---------------------------------------------------------------------------------------------
// Piping: racks with lanes, routes from nozzles to lanes, and emitting the routed runs.

struct Interval {
    int lo, hi;
};

// Pipes run along X in lanes (level x slot). Each lane records what occupies it, so that routes
// do not overlap; pipes enter a rack from the side at distinct x positions ("branches").
struct Rack {
    int x0 = 0, x1 = 0;       // extent along X
    int z_centre = 0;
    int half_width = 12;      // columns or sleeper ends at z_centre +- half_width
    std::vector<int> levels;  // pipe axis heights
    int slots = 7;
    int slot_pitch = 3;
    bool steel = true;        // portal frames, or concrete sleepers at grade

    struct Carried {
        int level, slot, lo, hi, pipe_class;
    };
    std::vector<std::vector<Interval>> lanes;
    std::vector<int> branches;
    std::vector<Carried> carried;

    void init() { lanes.assign(levels.size() * static_cast<size_t>(slots), {}); }
    int slotZ(int slot) const { return z_centre + (2 * slot - (slots - 1)) * slot_pitch / 2; }
    int beamTop(int level) const { return levels[level] - 2; }  // pipes sit on 0.5 m shoes
    // Height above its lane at which a pipe crosses over before dropping in.
    static int climb(int pipe_class) { return std::max(4, 2 * kPipeClasses[pipe_class].bend); }

    std::vector<Interval>& lane(int level, int slot) { return lanes[static_cast<size_t>(level * slots + slot)]; }
    bool isFree(int level, int slot, int lo, int hi)
    {
        for (const Interval& i : lane(level, slot))
            if (lo - 2 <= i.hi && i.lo <= hi + 2) return false;
        return true;
    }
    void reserve(int level, int slot, int lo, int hi) { lane(level, slot).push_back({lo, hi}); }
    bool branchFree(int x) const
    {
        for (int b : branches)
            if (std::abs(b - x) < 3) return false;
        if (!steel) return true;
        int into_bay = ((x - x0) % kBay + kBay) % kBay;  // keep clear of the portal frames
        return into_bay >= 3 && into_bay <= kBay - 3;
    }
};

// Where a pipe leaves its equipment.
struct Nozzle {
    Grid point;             // first point of the pipe
    Grid dir;               // unit axis direction the pipe leaves in
    int pipe_class = 1;
    bool flanged = true;    // a visible flange; false where the start is buried in a shell
    int out = 0;            // for sideways nozzles: how far out before turning
    int min_run = 0;        // lowest height at which the pipe may cross to the rack
    int max_run = 1 << 20;  // highest (the floor above)
};

// A pipe routed on the grid.
struct PipeRun {
    std::vector<Grid> points;
    int pipe_class = 1;
    bool flange_start = true, flange_end = true;
    bool valve = false;  // on the first straight long enough for one
    ValveStyle valve_style = ValveStyle::kGate;
    int max_spool = 24;
    glm::vec3 colour{0.6f};
};

Grid axisOf(Grid d) { return glm::clamp(d, Grid(-1), Grid(1)); }
int lengthOf(Grid d) { return std::abs(d.x) + std::abs(d.y) + std::abs(d.z); }

// Drops repeated points and merges straight-through ones; false if the path doubles back or
// leaves the axes.
bool simplify(std::vector<Grid>& points)
{
    std::vector<Grid> out;
    for (const Grid& p : points) {
        if (!out.empty() && out.back() == p) continue;
        if (out.size() >= 2) {
            Grid d0 = axisOf(out.back() - out[out.size() - 2]), d1 = axisOf(p - out.back());
            int dot = d0.x * d1.x + d0.y * d1.y + d0.z * d1.z;
            if (dot < 0) return false;
            if (dot > 0) out.pop_back();
        }
        out.push_back(p);
    }
    for (size_t i = 0; i + 1 < out.size(); ++i) {
        Grid d = out[i + 1] - out[i];
        if ((d.x != 0) + (d.y != 0) + (d.z != 0) != 1) return false;
    }
    points = std::move(out);
    return points.size() >= 2;
}

// Every straight must be long enough for the elbows at its ends.
bool fitsBends(const std::vector<Grid>& points, int bend)
{
    for (size_t i = 0; i + 1 < points.size(); ++i) {
        int need = (i > 0 ? bend : 0) + (i + 2 < points.size() ? bend : 0);
        if (lengthOf(points[i + 1] - points[i]) < need) return false;
    }
    return true;
}

// How one end of a pipe reaches its lane: out of the nozzle, up or down to a crossing height,
// across to above (or level with) the slot, down into the lane.
struct Approach {
    std::vector<Grid> points;
    std::vector<std::array<int, 2>> crossings;  // (level, slot) lanes it passes through at x
    int x = 0;
};

std::optional<Approach> approachLane(const Rack& rack, const Nozzle& n, int level, int slot)
{
    const PipeClass& pipe = kPipeClasses[n.pipe_class];
    int lane_y = rack.levels[level], zs = rack.slotZ(slot);
    Grid p1 = n.dir.y != 0 ? n.point : n.point + n.dir * n.out;
    int run = std::max(lane_y + Rack::climb(n.pipe_class), n.min_run);
    if (n.dir.y > 0) run = std::max(run, n.point.y + 2 * pipe.bend + 2);
    if (run > n.max_run) return std::nullopt;

    Approach a;
    a.x = p1.x;
    a.points = {n.point, p1, {p1.x, run, p1.z}, {p1.x, run, zs}, {p1.x, lane_y, zs}};
    bool from_low_z = p1.z < zs;
    for (int l = 0; l < static_cast<int>(rack.levels.size()); ++l) {
        int y = rack.levels[l];
        if (std::abs(run - y) < 4) {  // the crossing passes through this level's pipes
            for (int s = 0; s < rack.slots; ++s) {
                bool between = from_low_z ? s < slot : s > slot;
                if (between || (s == slot && l != level)) a.crossings.push_back({l, s});
            }
        } else if (l != level && y > lane_y && y < run) {  // the drop passes this level's slot
            a.crossings.push_back({l, slot});
        }
    }
    return a;
}

// Colour and valve choices for a routed run.
PipeRun finishRun(std::vector<Grid> points, int pipe_class, bool flange_start, bool flange_end, Rng& rng)
{
    PipeRun run;
    run.points = std::move(points);
    run.pipe_class = pipe_class;
    run.flange_start = flange_start;
    run.flange_end = flange_end;
    run.colour = rng.pick(kServiceColours);
    run.max_spool = rng.pick(std::array<int, 3>{16, 20, 24});
    if (rng.chance(0.7)) {
        run.valve = true;  // isolation valve near the equipment
        run.valve_style = rng.chance(0.7) ? ValveStyle::kGate : ValveStyle::kControl;
    }
    return run;
}

// Routes a pipe from nozzle a along a free lane either to nozzle b or out at an end of the rack.
std::optional<PipeRun> routeToRack(Rack& rack, const Nozzle& a, const Nozzle* b, Rng& rng)
{
    std::vector<std::array<int, 2>> options;
    for (int l = 0; l < static_cast<int>(rack.levels.size()); ++l)
        for (int s = 0; s < rack.slots; ++s) options.push_back({l, s});
    rng.shuffle(options);
    int bend = kPipeClasses[a.pipe_class].bend;
    bool exit_low = rng.chance(0.5);
    for (const auto& [level, slot] : options) {
        std::optional<Approach> first = approachLane(rack, a, level, slot);
        if (!first || !rack.branchFree(first->x)) continue;
        std::optional<Approach> second;
        std::vector<Grid> points = first->points;
        int far_x = exit_low ? rack.x0 : rack.x1;
        if (b) {
            second = approachLane(rack, *b, level, slot);
            if (!second || !rack.branchFree(second->x) || std::abs(second->x - first->x) < 3) continue;
            points.insert(points.end(), second->points.rbegin(), second->points.rend());
            far_x = second->x;
        } else {
            points.push_back({far_x, rack.levels[level], rack.slotZ(slot)});
        }
        int lo = std::min(first->x, far_x), hi = std::max(first->x, far_x);
        if (!rack.isFree(level, slot, lo, hi)) continue;
        bool crossings_free = true;
        for (const Approach* end : {&*first, second ? &*second : nullptr}) {
            if (!end) continue;
            for (const auto& [l, s] : end->crossings) crossings_free = crossings_free && rack.isFree(l, s, end->x, end->x);
        }
        if (!crossings_free || !simplify(points) || !fitsBends(points, bend)) continue;

        rack.reserve(level, slot, lo, hi);
        rack.carried.push_back({level, slot, lo, hi, a.pipe_class});
        for (const Approach* end : {&*first, second ? &*second : nullptr}) {
            if (!end) continue;
            rack.branches.push_back(end->x);
            for (const auto& [l, s] : end->crossings) rack.reserve(l, s, end->x, end->x);
        }
        return finishRun(std::move(points), a.pipe_class, a.flanged, b ? b->flanged : true, rng);
    }
    return std::nullopt;
}

// A straight pipe of whole spools from `from` along `dir`; joints between spools are flanged.
void emitStraight(Unit& u, const PipeRun& run, Grid from, Grid dir, int length, bool flange_start, bool flange_end)
{
    if (length <= 0) return;
    int pieces = (length + run.max_spool - 1) / run.max_spool;
    glm::vec3 up = dir.y != 0 ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    Grid p = from;
    for (int i = 0; i < pieces; ++i) {
        int piece = length / pieces + (i < length % pieces ? 1 : 0);
        int flanges = ((i > 0 || flange_start) ? 1 : 0) | ((i + 1 < pieces || flange_end) ? 2 : 0);
        u.add({Part::kSpool, run.pipe_class, piece, flanges}, orient(metres(p), glm::vec3(dir), up), run.colour);
        p += dir * piece;
    }
}

// Places a routed run: straights split into spools, elbows at the corners, perhaps a valve.
void emitPipe(Unit& u, const PipeRun& run)
{
    const PipeClass& pipe = kPipeClasses[run.pipe_class];
    size_t n = run.points.size();
    bool valve = run.valve;
    for (size_t i = 0; i + 1 < n; ++i) {
        Grid a = run.points[i], b = run.points[i + 1];
        Grid dir = axisOf(b - a);
        int start = i > 0 ? pipe.bend : 0, end = i + 2 < n ? pipe.bend : 0;
        int length = lengthOf(b - a) - start - end;
        bool flange_a = i == 0 && run.flange_start, flange_b = i + 2 == n && run.flange_end;  // elbows are welded
        Grid from = a + dir * start;
        if (valve && length >= pipe.valve + 4) {
            valve = false;
            int before = std::min(length - pipe.valve - 2, 2 + pipe.bend);
            emitStraight(u, run, from, dir, before, flange_a, true);
            glm::vec3 stem = dir.y != 0 ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
            u.add({Part::kValve, run.pipe_class, static_cast<int>(run.valve_style)}, orient(metres(from + dir * before), glm::vec3(dir), stem),
                  kValveColours[static_cast<size_t>(run.valve_style)]);
            emitStraight(u, run, from + dir * (before + pipe.valve), dir, length - before - pipe.valve, true, flange_b);
        } else {
            emitStraight(u, run, from, dir, length, flange_a, flange_b);
        }
        if (i + 2 < n) {  // the elbow at b
            Grid next = axisOf(run.points[i + 2] - b);
            glm::vec3 din(dir), dout(next);
            u.add({Part::kElbow, run.pipe_class, 90}, orient(metres(b - dir * pipe.bend), din, glm::cross(din, dout)), run.colour);
        }
    }
}

// Straight pipes the full length of every lane still empty: the rack's through traffic.
void addThroughLines(Rack& rack, Rng& rng, std::vector<PipeRun>& runs)
{
    for (int l = 0; l < static_cast<int>(rack.levels.size()); ++l) {
        for (int s = 0; s < rack.slots; ++s) {
            if (!rack.lane(l, s).empty() || !rng.chance(0.75)) continue;
            int pipe_class = rng.pick(std::array<int, 6>{0, 1, 1, 2, 2, 3});
            int y = rack.levels[l], z = rack.slotZ(s);
            rack.reserve(l, s, rack.x0, rack.x1);
            rack.carried.push_back({l, s, rack.x0, rack.x1, pipe_class});
            PipeRun run = finishRun({{rack.x0, y, z}, {rack.x1, y, z}}, pipe_class, true, true, rng);
            run.valve = false;
            runs.push_back(std::move(run));
        }
    }
}

// Portal frames (or sleepers at grade) every bay, carrying the lanes.
void buildRack(Unit& u, const Rack& rack)
{
    for (int x = rack.x0; x <= rack.x1; x += kBay) {
        float xm = metres(x), zc = metres(rack.z_centre), half = metres(rack.half_width);
        if (!rack.steel) {
            addBox(u, {xm, 0.0f, zc}, {0.3f, metres(rack.beamTop(0)), 2.0f * half + 0.6f}, kConcrete);
            continue;
        }
        float top = metres(rack.beamTop(static_cast<int>(rack.levels.size()) - 1));
        for (float z : {zc - half, zc + half}) {
            addBox(u, {xm, 0.0f, z}, {0.8f, 0.3f, 0.8f}, kConcrete);
            addColumn(u, {xm, 0.3f, z}, top - 0.3f, kColumnSection, u.steel);
        }
        for (int l = 0; l < static_cast<int>(rack.levels.size()); ++l)
            addBeam(u, {xm, 0.0f, zc - half}, {0, 0, 1}, 2.0f * half, metres(rack.beamTop(l)), kMainBeam, u.steel);
        if (x + kBay <= rack.x1) {  // longitudinal ties below the lowest lane, clear of crossings
            for (float z : {zc - half, zc + half})
                addBeam(u, {xm, 0.0f, z}, {1, 0, 0}, kBayMetres, metres(rack.beamTop(0)), kSecondaryBeam, u.steel);
        }
    }
}

// Shoes under every carried pipe on every portal or sleeper it passes.
void addShoes(Unit& u, const Rack& rack)
{
    for (const Rack::Carried& c : rack.carried) {
        float radius = kPipeClasses[c.pipe_class].radius;
        for (int x = rack.x0; x <= rack.x1; x += kBay) {
            if (x <= c.lo || x >= c.hi) continue;
            glm::vec3 base(metres(x), metres(rack.beamTop(c.level)), metres(rack.slotZ(c.slot)));
            addBox(u, base, {0.3f, 0.5f - radius, 2.0f * radius + 0.04f}, u.steel);
        }
    }
}

// Routes every nozzle: a share are paired across the rack, the rest leave at a rack end.
void routeNozzles(Unit& u, Rack& rack, std::vector<Nozzle> near, std::vector<Nozzle> far, std::vector<PipeRun>& runs)
{
    u.rng.shuffle(far);
    size_t next_far = 0;
    for (const Nozzle& n : near) {
        const Nozzle* partner = nullptr;
        if (next_far < far.size() && u.rng.chance(0.4)) partner = &far[next_far++];
        std::optional<PipeRun> run = routeToRack(rack, n, partner, u.rng);
        if (!run && partner) run = routeToRack(rack, n, nullptr, u.rng);
        if (run) runs.push_back(std::move(*run));
    }
    for (size_t i = next_far; i < far.size(); ++i) {
        std::optional<PipeRun> run = routeToRack(rack, far[i], nullptr, u.rng);
        if (run) runs.push_back(std::move(*run));
    }
}

// ---------------------------------------------------------------------------------------------
// Equipment.

// The grid z of a point just inside a vertical shell (centre z, radius) at x offset `offset`.
int insideShell(int centre_z, float radius, float offset, int side)
{
    float half_chord = std::sqrt(radius * radius - offset * offset);
    return centre_z + side * static_cast<int>(std::floor(half_chord / kStep - 0.4f));
}

// A vertical vessel on the grid; returns its top (grid).
int addVessel(Unit& u, Grid base, int radius, int height, Roof roof, glm::vec3 colour)
{
    u.add({Part::kVessel, radius, height, static_cast<int>(roof)}, at(metres(base)), colour);
    return base.y + height + (roof == Roof::kDome ? radius / 2 : 0);
}

// Ring platforms every 6 m and caged ladders between them on the +Z side of a vessel.
void addPlatformsAndLadders(Unit& u, Grid centre, int radius, int height)
{
    std::vector<int> landings;
    for (int y = kBay; y < height - 4; y += kBay) landings.push_back(y);
    landings.push_back(height);
    int below = 0;
    glm::vec3 ladder(metres(centre.x), 0.0f, metres(centre.z + radius) + 1.15f);
    for (int y : landings) {
        u.add({Part::kPlatform, radius, 4}, at({metres(centre.x), metres(y), metres(centre.z)}), kGratingGrey);
        ladder.y = metres(below);
        u.add({Part::kLadder, y - below}, at(ladder), kSafetyYellow);
        below = y;
    }
}

// A pump whose suction faces +Z, at grid point (x, 0, z) of its base centre.
void addPump(Unit& u, Grid base, int pipe_class)
{
    u.add({Part::kPump, pipe_class}, at(metres(base)), kPumpBlue);
}

// A horizontal drum (or exchanger) along X standing at base; returns its top (grid).
int addDrum(Unit& u, Grid base, int radius, int length, bool exchanger)
{
    u.add({Part::kDrum, radius, length, exchanger ? 1 : 0}, turned(metres(base), 1), exchanger ? kSteelColours[2] * 1.2f : kVesselWhite);
    return base.y + 2 * radius + steps(kSaddleHeight);
}

// ---------------------------------------------------------------------------------------------
// Steel structure: columns, beams, grating floors, railings, bracing and a stair tower.

struct Structure {
    int x0 = 0, z0 = 0;  // south-west corner, grid
    int nx = 3, nz = 2, floors = 3;
};

float floorY(int floor) { return kFloorHeight * static_cast<float>(floor); }

void buildFrame(Unit& u, const Structure& s)
{
    float ox = metres(s.x0), oz = metres(s.z0);
    float top = floorY(s.floors) - 0.03f;
    for (int i = 0; i <= s.nx; ++i) {
        for (int j = 0; j <= s.nz; ++j) {
            glm::vec3 node(ox + kBayMetres * static_cast<float>(i), 0.0f, oz + kBayMetres * static_cast<float>(j));
            addBox(u, node, {0.8f, 0.3f, 0.8f}, kConcrete);
            for (int f = 0; f < s.floors; ++f) {  // one column piece per storey, as fabricated
                float y0 = f == 0 ? 0.3f : floorY(f), y1 = f + 1 == s.floors ? top : floorY(f + 1);
                addColumn(u, {node.x, y0, node.z}, y1 - y0, kColumnSection, u.steel);
            }
        }
    }
    // X bracing in the end frames.
    for (int f = 0; f < s.floors; ++f) {
        float y0 = f == 0 ? 0.3f : floorY(f), y1 = floorY(f + 1) - 0.5f;
        for (int i : {0, s.nx}) {
            float x = ox + kBayMetres * static_cast<float>(i);
            addBrace(u, {x, y0, oz}, {x, y1, oz + kBayMetres}, u.steel);
            addBrace(u, {x, y0, oz + kBayMetres}, {x, y1, oz}, u.steel);
        }
    }
}

void buildFloor(Unit& u, const Structure& s, int floor)
{
    float ox = metres(s.x0), oz = metres(s.z0), y = floorY(floor), beam_top = y - 0.03f;
    auto bx = [&](int i) { return ox + kBayMetres * static_cast<float>(i); };
    auto bz = [&](int j) { return oz + kBayMetres * static_cast<float>(j); };
    for (int j = 0; j <= s.nz; ++j)
        for (int i = 0; i < s.nx; ++i) addBeam(u, {bx(i), 0, bz(j)}, {1, 0, 0}, kBayMetres, beam_top, kMainBeam, u.steel);
    for (int i = 0; i <= s.nx; ++i)
        for (int j = 0; j < s.nz; ++j) addBeam(u, {bx(i), 0, bz(j)}, {0, 0, 1}, kBayMetres, beam_top, kMainBeam, u.steel);
    for (int j = 0; j < s.nz; ++j)
        for (int i = 0; i < s.nx; ++i) addBeam(u, {bx(i), 0, bz(j) + 3.0f}, {1, 0, 0}, kBayMetres, beam_top, kSecondaryBeam, u.steel);
    // Grating: 1 m x 3 m panels, twelve per bay, bars across the 1 m span.
    for (int j = 0; j < s.nz; ++j)
        for (int i = 0; i < s.nx; ++i)
            for (int p = 0; p < 12; ++p) {
                glm::vec3 corner(bx(i) + 3.0f * static_cast<float>(p / 6), y, bz(j) + static_cast<float>(p % 6 + 1));
                u.add({Part::kGrating, 4, kBay / 2}, turned(corner, 1), kGratingGrey);
            }
    // Railings round the edge in 3 m sections, open where the stair arrives.
    for (int i = 0; i < 2 * s.nx; ++i) {
        float x = ox + 3.0f * static_cast<float>(i);
        if (i > 1) addRailing(u, {x, y, bz(0) + 0.05f}, kBay / 2, false);
        addRailing(u, {x, y, bz(s.nz) - 0.05f}, kBay / 2, false);
    }
    for (int j = 0; j < 2 * s.nz; ++j) {
        float z = oz + 3.0f * static_cast<float>(j);
        addRailing(u, {bx(0) + 0.05f, y, z}, kBay / 2, true);
        addRailing(u, {bx(s.nx) - 0.05f, y, z}, kBay / 2, true);
    }
}

// Two flights and a landing per storey along the south face, outside the structure.
void buildStairTower(Unit& u, const Structure& s)
{
    float ox = metres(s.x0), oz = metres(s.z0);
    PartKey flight{Part::kStair, 10, 14, 4};  // 2.5 m rise over 3.5 m, 1 m wide
    for (int f = 0; f < s.floors; ++f) {
        float y = floorY(f);
        u.add(flight, turned({ox + 0.6f, y, oz - 1.75f}, 1), kSafetyYellow);
        u.add({Part::kGrating, 5, 9}, at({ox + 4.1f, y + 2.5f, oz - 2.25f}), kGratingGrey);
        u.add(flight, turned({ox + 4.1f, y + 2.5f, oz - 0.7f}, 3), kSafetyYellow);
        u.add({Part::kGrating, 5, 9}, at({ox - 0.65f, y + kFloorHeight, oz - 2.25f}), kGratingGrey);
    }
    float height = floorY(s.floors);
    for (glm::vec2 p : {glm::vec2(ox - 0.65f, oz - 2.25f), glm::vec2(ox + 5.35f, oz - 2.25f), glm::vec2(ox + 5.35f, oz - 0.25f)})
        addColumn(u, {p.x, 0.0f, p.y}, height, kLightSection, u.steel);
}

// Drums on the floors; those in the bay row next to the rack get nozzles piped to it.
void addStructureEquipment(Unit& u, const Structure& s, std::vector<Nozzle>& nozzles)
{
    for (int f = 1; f <= s.floors; ++f) {
        for (int j = 0; j < s.nz; ++j) {
            for (int i = 0; i < s.nx; ++i) {
                if (!u.rng.chance(0.4)) continue;
                int radius = u.rng.range(3, 5), length = u.rng.pick(std::array<int, 3>{12, 14, 16});
                Grid base(s.x0 + kBay * i + 12, steps(floorY(f)), s.z0 + kBay * j + 12);
                int top = addDrum(u, base, radius, length, false);
                if (j + 1 < s.nz) continue;
                for (int side : {-1, 1}) {
                    Nozzle n;
                    n.point = {base.x + side * (length / 4), top, base.z};
                    n.dir = {0, 1, 0};
                    n.pipe_class = u.rng.range(0, 2);
                    if (f < s.floors) n.max_run = steps(floorY(f + 1) - 1.0f);
                    nozzles.push_back(n);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Units.

struct UnitPlan {
    float width = 0, depth = 0;  // metres
    size_t first_object = 0, end_object = 0;
};

// The unit's concrete pad, and asphalt out to the middle of the surrounding roads.
void addPad(Unit& u)
{
    float w = metres(u.width), d = metres(u.depth);
    addBox(u, {w * 0.5f, -0.2f, d * 0.5f}, {w, 0.2f, d}, kConcrete);
    addBox(u, {w * 0.5f, -0.25f, d * 0.5f}, {w + kRoad, 0.2f, d + kRoad}, kAsphalt);
}

// Exchangers at grade in the bays beside the structure.
void addGradeExchangers(Unit& u, const Structure& s, int bays, std::vector<Nozzle>& nozzles)
{
    for (int k = 0; k < bays; ++k) {
        if (k * kBay >= s.x0 && k * kBay < s.x0 + s.nx * kBay) continue;
        for (int j = 0; j < s.nz; ++j) {
            if (!u.rng.chance(0.5)) continue;
            int radius = u.rng.range(2, 4), length = u.rng.range(16, 20);
            Grid base(k * kBay + 12, 0, s.z0 + kBay * j + 12);
            int top = addDrum(u, base, radius, length, true);
            Nozzle n;
            n.point = {base.x + length / 4 * (u.rng.chance(0.5) ? 1 : -1), top, base.z};
            n.dir = {0, 1, 0};
            n.pipe_class = u.rng.range(0, 2);
            nozzles.push_back(n);
        }
    }
}

struct Row {
    int z = 0;           // centre line, grid
    int max_radius = 0;  // grid
    int max_top = 0;     // grid
};

// Row 1 north of the rack: vessels with pumps in front of them, the pumps' discharge to the rack.
Row addVesselRow(Unit& u, int bays, int pump_z, int row_z, std::vector<Nozzle>& nozzles, std::vector<PipeRun>& runs)
{
    Row row;
    row.z = row_z;
    struct Pick {
        int x, radius, height;
    };
    std::vector<Pick> picks;
    for (int k = 0; k < bays; ++k) {
        if (!u.rng.chance(0.65)) continue;
        picks.push_back({k * kBay + 12, u.rng.pick(std::array<int, 4>{4, 6, 8, 10}), 4 * u.rng.range(3, 8)});
        row.max_radius = std::max(row.max_radius, picks.back().radius);
    }
    for (const Pick& p : picks) {
        int top = addVessel(u, {p.x, 0, row.z}, p.radius, p.height, Roof::kDome, kVesselWhite);
        row.max_top = std::max(row.max_top, top);
        int pipe_class = u.rng.range(0, 2);
        nozzles.push_back({{p.x, top, row.z}, {0, 1, 0}, pipe_class});
        if (p.radius < 6) continue;
        Nozzle side{{p.x - 4, 4 * u.rng.range(1, p.height / 4 - 1), insideShell(row.z, metres(p.radius), 1.0f, -1)}, {0, 0, -1}, u.rng.range(1, 2), false};
        side.out = 4 + kPipeClasses[side.pipe_class].bend;
        nozzles.push_back(side);
        if (!u.rng.chance(0.8)) continue;
        // Suction straight from the shell into the pump; discharge up to the rack.
        int suction_class = u.rng.range(1, 2);
        addPump(u, {p.x + 4, 0, pump_z}, suction_class);
        Grid start(p.x + 4, 3, insideShell(row.z, metres(p.radius), 1.0f, -1));
        PipeRun suction = finishRun({start, {p.x + 4, 3, pump_z + 3}}, suction_class, false, true, u.rng);
        if (lengthOf(suction.points[1] - start) >= 4) runs.push_back(suction);
        nozzles.push_back({{p.x + 4, steps(kPumpDischarge.y), pump_z}, {0, 1, 0}, suction_class});
    }
    return row;
}

// Row 2: columns (towers) with platforms and ladders, or large vessels; piped over row 1.
Row addTowerRow(Unit& u, int bays, int row_z, int clear_height, std::vector<Nozzle>& nozzles)
{
    Row row;
    row.z = row_z;
    bool towers = u.rng.chance(0.55);
    for (int k = 0; k < bays; k += 2) {
        if (!u.rng.chance(0.8)) continue;
        int x = k * kBay + 12;
        int radius = towers ? u.rng.pick(std::array<int, 4>{6, 8, 10, 12}) : u.rng.pick(std::array<int, 3>{12, 14, 16});
        int height = towers ? 16 * u.rng.range(5, 11) : 8 * u.rng.range(4, 7);
        int top = addVessel(u, {x, 0, row.z}, radius, height, Roof::kDome, towers ? kVesselWhite * 0.95f : kTankWhite);
        addPlatformsAndLadders(u, {x, 0, row.z}, radius, height);
        row.max_top = std::max(row.max_top, top);
        int min_run = clear_height + 6;
        Nozzle overhead{{x, top, row.z}, {0, 1, 0}, u.rng.range(2, 3)};
        overhead.min_run = min_run;
        nozzles.push_back(overhead);
        for (int side : {-1, 1}) {
            Nozzle n{{x + 4 * side, 4 * u.rng.range(2, height / 4 - 2), insideShell(row.z, metres(radius), 1.0f, -1)}, {0, 0, -1}, u.rng.range(1, 2), false};
            n.out = 4 + kPipeClasses[n.pipe_class].bend;
            n.min_run = min_run;
            nozzles.push_back(n);
        }
    }
    return row;
}

// A process unit: a steel structure south of a pipe rack, vessel and tower rows north of it.
void buildProcessUnit(Unit& u)
{
    Rng& rng = u.rng;
    int bays = rng.range(7, 11);
    Structure s;
    s.nx = rng.range(2, std::min(5, bays - 2));
    s.nz = rng.range(2, 3);
    s.floors = rng.range(2, 4);
    s.x0 = kBay * rng.range(0, bays - s.nx);
    s.z0 = 12;

    Rack rack;
    rack.x1 = bays * kBay;
    rack.z_centre = s.z0 + s.nz * kBay + 8 + rack.half_width;
    for (int l = 0, n = rng.range(2, 3); l < n; ++l) rack.levels.push_back(22 + 12 * l);  // 5.5, 8.5, 11.5 m
    rack.init();

    // North of the rack: pumps, then vessels of up to 2.5 m radius, then towers of up to 4 m.
    int pump_z = rack.z_centre + rack.half_width + 10;
    int row1_z = pump_z + 3 + 8 + 10, row2_z = row1_z + 10 + 16 + 16;
    u.width = rack.x1;
    u.depth = row2_z + 16 + 16;
    std::vector<Nozzle> north, south;
    std::vector<PipeRun> runs;
    addPad(u);
    buildRack(u, rack);
    buildFrame(u, s);
    for (int f = 1; f <= s.floors; ++f) buildFloor(u, s, f);
    buildStairTower(u, s);
    addStructureEquipment(u, s, south);
    addGradeExchangers(u, s, bays, south);
    Row row1 = addVesselRow(u, bays, pump_z, row1_z, north, runs);
    addTowerRow(u, bays, row2_z, std::max(row1.max_top, rack.levels.back()), north);

    routeNozzles(u, rack, north, south, runs);
    addThroughLines(rack, rng, runs);
    for (const PipeRun& run : runs) emitPipe(u, run);
    addShoes(u, rack);
}

// A tank farm: rows of large tanks (or spheres) inside a bund wall, piped along a sleeper way.
void buildTankFarm(Unit& u)
{
    Rng& rng = u.rng;
    bool spheres = rng.chance(0.3);
    int nx = rng.range(2, 4), nz = spheres ? 1 : rng.range(1, 2);
    int radius = spheres ? 4 * rng.range(5, 8) : 4 * rng.range(6, 13);
    int pitch = 2 * radius + 40;  // 10 m between shells

    Rack rack;
    rack.steel = false;
    rack.z_centre = 20;
    rack.levels = {3};  // 0.75 m: pipes on sleepers
    rack.x1 = nx * pitch;
    rack.init();
    int first_row = rack.z_centre + rack.half_width + 16 + radius;
    u.width = rack.x1;
    u.depth = first_row + (nz - 1) * pitch + radius + 16;
    addPad(u);
    buildRack(u, rack);

    std::vector<Nozzle> nozzles;
    for (int j = 0; j < nz; ++j) {
        for (int i = 0; i < nx; ++i) {
            Grid c(pitch / 2 + i * pitch, 0, first_row + j * pitch);
            glm::vec3 centre = metres(c);
            if (spheres) {
                u.add({Part::kSphere, radius}, at(centre), kTankWhite);
                nozzles.push_back({{c.x, steps(kSphereLegHeight) + 1, c.z}, {0, -1, 0}, rng.range(1, 2), false});
                continue;
            }
            int height = 8 * rng.range(4, 9);
            u.add({Part::kVessel, radius + 2, 1, static_cast<int>(Roof::kFlat)}, at(centre), kConcrete);
            addVessel(u, c, radius, height, Roof::kCone, kTankWhite);
            u.add({Part::kPlatform, radius, 3}, at(centre + glm::vec3(0, metres(height), 0)), kGratingGrey);
            u.add({Part::kLadder, height}, at(centre + glm::vec3(0, 0, metres(radius) + 0.9f)), kSafetyYellow);
            int pipe_class = rng.range(1, 3);
            if (j == 0) {  // front row: straight out towards the sleepers
                for (int side : {-1, 1}) {
                    int offset = side * (radius / 2);
                    Nozzle n{{c.x + offset, 7, insideShell(c.z, metres(radius), metres(offset), -1)}, {0, 0, -1}, pipe_class, false};
                    n.out = 4 + kPipeClasses[pipe_class].bend;
                    nozzles.push_back(n);
                }
            } else {  // back row: out sideways into the gap, then forwards between the front tanks
                int side = i == 0 ? 1 : (i + 1 == nx ? -1 : (rng.chance(0.5) ? 1 : -1));  // towards a gap
                Nozzle n{{c.x + side * (radius - 1), 7, c.z}, {side, 0, 0}, pipe_class, false};
                n.out = 20;
                nozzles.push_back(n);
            }
        }
    }
    // Bund wall in 10 m lengths around the tanks.
    float x0 = 1.0f, x1 = metres(u.width) - 1.0f, z0 = metres(first_row - radius) - 2.0f, z1 = metres(u.depth) - 1.0f;
    auto wall = [&](glm::vec2 a, glm::vec2 b) {
        float length = glm::length(b - a);
        int pieces = std::max(1, static_cast<int>(std::ceil(length / 10.0f)));
        glm::vec2 dir = (b - a) / length;
        for (int p = 0; p < pieces; ++p) {
            float l = length / static_cast<float>(pieces);
            glm::vec2 mid = a + dir * (l * (static_cast<float>(p) + 0.5f));
            glm::vec3 size = dir.x != 0.0f ? glm::vec3(l, 1.2f, 0.3f) : glm::vec3(0.3f, 1.2f, l);
            addBox(u, {mid.x, 0.0f, mid.y}, size, kConcrete);
        }
    };
    wall({x0, z0}, {x1, z0});
    wall({x0, z1}, {x1, z1});
    wall({x0, z0}, {x0, z1});
    wall({x1, z0}, {x1, z1});

    std::vector<PipeRun> runs;
    routeNozzles(u, rack, nozzles, {}, runs);
    addThroughLines(rack, rng, runs);
    for (const PipeRun& run : runs) emitPipe(u, run);
    addShoes(u, rack);
}

UnitPlan buildUnit(Placer& placer, uint64_t seed)
{
    Rng rng(seed);
    Unit u{placer, rng, rng.pick(kSteelColours)};
    if (rng.chance(0.22)) buildTankFarm(u);
    else buildProcessUnit(u);
    return {metres(u.width), metres(u.depth)};
}

struct Packing {
    std::vector<glm::vec2> origins;  // each unit's corner
    glm::vec2 size{0.0f};
    float aspect() const { return std::max(size.x / size.y, size.y / size.x); }
};

// Units left to right in rows no wider than row_width, roads between them, the odd empty lot.
Packing packRows(const std::vector<UnitPlan>& units, float row_width, Rng rng)
{
    Packing packing;
    float x = 0.0f, z = 0.0f, row_depth = 0.0f;
    for (const UnitPlan& u : units) {
        if (rng.chance(0.08)) x += kBayMetres * static_cast<float>(rng.range(4, 8));  // an empty lot
        if (x > 0.0f && x + u.width > row_width) {
            z += row_depth + kRoad;
            x = row_depth = 0.0f;
        }
        packing.origins.push_back({x, z});
        packing.size.x = std::max(packing.size.x, x + u.width);
        x += u.width + kRoad;
        row_depth = std::max(row_depth, u.depth);
    }
    packing.size.y = z + row_depth;
    return packing;
}

// Packs the units into a roughly square site centred on the origin and moves every object into
// place. Rows come out deeper than their units on average, so the row width is refined a few
// times from the square root of the total area.
void layOutSite(Scene& scene, const std::vector<UnitPlan>& units, const Rng& rng)
{
    double area = 0.0;
    float widest = 0.0f;
    for (const UnitPlan& u : units) {
        area += static_cast<double>(u.width + kRoad) * static_cast<double>(u.depth + kRoad);
        widest = std::max(widest, u.width);
    }
    float row_width = std::max(widest, static_cast<float>(std::sqrt(area)));
    Packing best = packRows(units, row_width, rng);
    for (int attempt = 0; attempt < 6; ++attempt) {
        Packing p = packRows(units, row_width, rng);
        if (p.aspect() < best.aspect()) best = p;
        row_width = std::max(widest, row_width * std::sqrt(p.size.y / p.size.x));
    }
    glm::vec2 centre = glm::round(best.size * 0.5f);
    for (size_t i = 0; i < units.size(); ++i) {
        glm::vec2 offset = best.origins[i] - centre;
        for (size_t o = units[i].first_object; o < units[i].end_object; ++o) {
            Object& object = scene.objects[o];
            object.transform[3] += glm::vec4(offset.x, 0.0f, offset.y, 0.0f);
            object.world_bounds = transformAabb(object.transform, scene.meshes[object.mesh].bounds);
        }
    }
}

}  // namespace

Scene generatePlant(const PlantParams& params)
{
    Scene scene;
    scene.name = "plant:" + std::to_string(params.triangles) + ":" + std::to_string(params.seed);
    uint64_t target = std::max(params.triangles, kMinTriangles);
    scene.objects.reserve(static_cast<size_t>(target / 400));  // parts average a few hundred triangles
    PartCache cache(scene);
    Placer placer(scene, cache, target, params.seed);
    std::vector<UnitPlan> units;
    while (!placer.full()) {
        size_t first = scene.objects.size();
        UnitPlan plan = buildUnit(placer, splitmix(params.seed * 0x100000001b3ull + units.size()));
        plan.first_object = first;
        plan.end_object = scene.objects.size();
        if (plan.end_object == first) break;  // nothing fits any more
        units.push_back(plan);
    }
    layOutSite(scene, units, Rng(splitmix(params.seed ^ 0x5173ull)));
    return scene;
}

}  // namespace tessera
