// Pipe routing on the grid: each run leaves its nozzle, climbs or drops to a crossing height,
// crosses to its lane and runs along it, checked against the lanes' occupancy and the bend
// radii; then the runs are placed part by part, and the rack's frames and shoes carry them.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/pipe_routing.h"

#include <algorithm>
#include <optional>
#include <utility>

namespace tessera::plant {
namespace {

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
        u.add({Part::Spool, run.pipe_class, piece, flanges}, orient(metres(p), glm::vec3(dir), up), run.colour);
        p += dir * piece;
    }
}

}  // namespace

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
        run.valve_style = rng.chance(0.7) ? ValveStyle::Gate : ValveStyle::Control;
    }
    return run;
}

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
            u.add({Part::Valve, run.pipe_class, static_cast<int>(run.valve_style)}, orient(metres(from + dir * before), glm::vec3(dir), stem),
                  kValveColours[static_cast<size_t>(run.valve_style)]);
            emitStraight(u, run, from + dir * (before + pipe.valve), dir, length - before - pipe.valve, true, flange_b);
        } else {
            emitStraight(u, run, from, dir, length, flange_a, flange_b);
        }
        if (i + 2 < n) {  // the elbow at b
            Grid next = axisOf(run.points[i + 2] - b);
            glm::vec3 din(dir), dout(next);
            u.add({Part::Elbow, run.pipe_class, 90}, orient(metres(b - dir * pipe.bend), din, glm::cross(din, dout)), run.colour);
        }
    }
}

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

}  // namespace tessera::plant
