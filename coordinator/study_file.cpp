#include "study_file.h"

#include <algorithm>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "crowd_options.h"
#include "run_options.h"
#include "scene/camera.h"
#include "util/error.h"
#include "util/file.h"
#include "util/json_error.h"
#include "util/parse.h"

namespace tessera {

namespace {

using Json = nlohmann::json;
constexpr uint64_t kMaxFileBytes = 1ull << 20;
constexpr uint64_t kMaxPoints = 10000;

const std::set<std::string> kTopKeys = {"name", "description", "scene", "path", "camera", "characters", "frames", "skip_frames",
                                        "repeats", "raster_threads", "balance_threads", "hang_timeout", "grid", "quick", "plot"};
const std::set<std::string> kQuickKeys = {"scene", "path", "frames", "skip_frames", "repeats", "raster_threads", "balance_threads", "grid"};
const std::set<std::string> kGridKeys = {"workers", "wall", "screen", "budget", "strips", "balance", "lod", "balancing",
                                         "device_memory", "crowd"};

class StudyReader {
public:
    explicit StudyReader(std::string name) : name_(std::move(name)) {}

    [[noreturn]] void fail(std::string_view problem) const
    {
        std::string message = name_ + ": " + std::string(problem);
        std::replace_if(message.begin(), message.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }, ' ');
        throw InputError(message);
    }

    static std::string shortText(const Json& value)
    {
        std::string text = value.dump();
        return text.size() <= 40 ? text : text.substr(0, 37) + "...";
    }

    void onlyKeys(const Json& object, const std::set<std::string>& allowed, const std::string& where) const
    {
        if (!object.is_object()) fail(fmt::format("{} must be an object, got {}", where, shortText(object)));
        for (const auto& [key, value] : object.items())
            if (!allowed.count(key))
                fail(fmt::format("unknown key \"{}\" in {} (expected one of: {})", key, where, fmt::join(allowed, ", ")));
    }

    uint64_t whole(const Json& value, const std::string& what, uint64_t lo, uint64_t hi) const
    {
        if (!value.is_number_integer() || (value.is_number_integer() && !value.is_number_unsigned() && value.get<int64_t>() < 0))
            fail(fmt::format("{} must be a whole number of at least {}, got {}", what, lo, shortText(value)));
        uint64_t v = value.get<uint64_t>();
        if (v < lo || v > hi) fail(fmt::format("{} is {}, outside [{}, {}]", what, v, lo, hi));
        return v;
    }

    std::string text(const Json& value, const std::string& what) const
    {
        if (!value.is_string()) fail(fmt::format("{} must be a string, got {}", what, shortText(value)));
        return value.get<std::string>();
    }

    // A grid axis: a non-empty array of values (one value alone counts as one).
    template <typename Read>
    auto axis(const Json& grid, const std::string& key, Read read) const
    {
        const Json& value = grid.at(key);
        Json list = value.is_array() ? value : Json::array({value});
        if (list.empty()) fail(fmt::format("grid.{} is empty: give at least one value", key));
        std::vector<decltype(read(list[0], std::string()))> out;
        for (size_t i = 0; i < list.size(); ++i) out.push_back(read(list[i], fmt::format("grid.{}[{}]", key, i)));
        return out;
    }

private:
    std::string name_;
};

// The file with its "quick" changes applied: top-level keys replaced, grid axes replaced one by one.
Json applyQuick(Json root)
{
    if (!root.contains("quick")) return root;
    const Json quick = root["quick"];
    for (const auto& [key, value] : quick.items()) {
        if (key == "grid") {
            for (const auto& [axis, values] : value.items()) root["grid"][axis] = values;
        } else {
            root[key] = value;
        }
    }
    return root;
}

}  // namespace

StudySpec loadStudyFile(const std::filesystem::path& file, bool quick)
{
    const std::string name = file.string();
    StudyReader r(name);
    std::string contents = readSmallFile(file, kMaxFileBytes, "study file");
    Json root;
    try {
        root = Json::parse(contents);
    } catch (const Json::exception& e) {
        r.fail("not valid JSON: " + jsonErrorText(e));
    }
    r.onlyKeys(root, kTopKeys, "the study");
    if (root.contains("quick")) {
        r.onlyKeys(root["quick"], kQuickKeys, "\"quick\"");
        if (root["quick"].contains("grid")) r.onlyKeys(root["quick"]["grid"], kGridKeys, "quick.grid");
    }
    if (quick) root = applyQuick(root);
    if (!root.contains("name")) r.fail("the study has no \"name\"");
    if (!root.contains("grid")) r.fail("the study has no \"grid\"");
    r.onlyKeys(root["grid"], kGridKeys, "\"grid\"");

    StudySpec spec;
    spec.name = r.text(root["name"], "name");
    if (spec.name.empty() || spec.name.size() > 64 ||
        !std::all_of(spec.name.begin(), spec.name.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-'; }))
        r.fail(fmt::format("name \"{}\": 1 to 64 of a-z, 0-9 and -", spec.name));
    if (root.contains("description")) spec.description = r.text(root["description"], "description");
    if (root.contains("scene")) spec.scene = r.text(root["scene"], "scene");
    if (root.contains("path")) {
        spec.path = r.text(root["path"], "path");
        if (spec.path != "walkthrough") spec.path = std::filesystem::absolute(file.parent_path() / spec.path).lexically_normal().string();
    }
    if (root.contains("camera")) {
        if (root.contains("path")) r.fail("give \"path\" or \"camera\", not both");
        spec.camera = r.text(root["camera"], "camera");
        try {
            parseCamera(spec.camera, Aabb{glm::vec3(-1.0f), glm::vec3(1.0f)});  // its form; the scene is not loaded yet
        } catch (const InputError& e) {
            r.fail(std::string("camera: ") + e.what());
        }
    }
    if (root.contains("characters")) {
        spec.characters = r.text(root["characters"], "characters");
        try {
            loadCharacters(spec.characters);  // names and files checked before anything runs
        } catch (const InputError& e) {
            r.fail(std::string("characters: ") + e.what());
        }
    }
    if (root.contains("frames")) spec.frames = r.whole(root["frames"], "frames", 1, 1'000'000);
    if (root.contains("skip_frames")) spec.skip_frames = r.whole(root["skip_frames"], "skip_frames", 0, 1'000'000);
    if (spec.skip_frames >= spec.frames) r.fail(fmt::format("skip_frames {} leaves none of the {} frames", spec.skip_frames, spec.frames));
    if (root.contains("repeats")) spec.repeats = uint32_t(r.whole(root["repeats"], "repeats", 1, 100));
    if (root.contains("raster_threads")) spec.raster_threads = int32_t(r.whole(root["raster_threads"], "raster_threads", 0, 256));
    if (root.contains("balance_threads")) spec.balance_threads = uint32_t(r.whole(root["balance_threads"], "balance_threads", 1, 256));
    if (root.contains("hang_timeout")) spec.hang_timeout_s = uint32_t(r.whole(root["hang_timeout"], "hang_timeout", 1, 3600));
    if (root.contains("plot")) {
        if (!root["plot"].is_object()) r.fail("plot must be an object");
        spec.plot_json = root["plot"].dump();
    }

    const Json& grid = root["grid"];
    auto number = [&](uint64_t lo, uint64_t hi) { return [&r, lo, hi](const Json& v, const std::string& what) { return uint32_t(r.whole(v, what, lo, hi)); }; };
    auto string = [&r](const Json& v, const std::string& what) { return r.text(v, what); };
    auto boolean = [&r](const Json& v, const std::string& what) {
        if (!v.is_boolean()) r.fail(fmt::format("{} must be true or false, got {}", what, StudyReader::shortText(v)));
        return v.get<bool>();
    };
    auto budget = [&r](const Json& v, const std::string& what) {
        if (v.is_number_integer()) return std::to_string(r.whole(v, what, 1, UINT64_MAX));
        return r.text(v, what);
    };
    if (grid.contains("workers") && grid.contains("wall")) r.fail("grid: give \"workers\" or \"wall\", not both");
    if (grid.contains("workers")) spec.grid.workers = r.axis(grid, "workers", number(1, kMaxWorkers));
    if (grid.contains("wall")) spec.grid.walls = r.axis(grid, "wall", string);
    if (grid.contains("screen")) spec.grid.screens = r.axis(grid, "screen", string);
    if (grid.contains("budget")) spec.grid.budgets = r.axis(grid, "budget", budget);
    if (grid.contains("strips")) spec.grid.strips = r.axis(grid, "strips", number(2, 1u << 20));
    if (grid.contains("balance")) spec.grid.balances = r.axis(grid, "balance", string);
    if (grid.contains("lod")) spec.grid.lod = r.axis(grid, "lod", boolean);
    if (grid.contains("balancing")) spec.grid.balancing = r.axis(grid, "balancing", boolean);
    if (grid.contains("device_memory")) spec.grid.device_memory = r.axis(grid, "device_memory", string);
    if (grid.contains("crowd")) spec.grid.crowd = r.axis(grid, "crowd", number(0, kMaxCrowd));
    if (!spec.characters.empty() && std::find_if(spec.grid.crowd.begin(), spec.grid.crowd.end(), [](uint32_t c) { return c > 0; }) ==
                                        spec.grid.crowd.end())
        r.fail("characters: needs a crowd in grid.crowd");

    Json canonical = root;
    canonical.erase("description");
    canonical.erase("plot");
    canonical.erase("quick");
    canonical["quick version"] = quick;
    spec.canonical = canonical.dump();
    return spec;
}

std::vector<StudyPoint> expandStudy(const StudySpec& spec, const std::string& out_dir)
{
    const StudyGrid& g = spec.grid;
    const std::vector<std::string> walls = g.walls.empty() ? std::vector<std::string>{""} : g.walls;
    const std::vector<uint32_t> workers = g.walls.empty() ? g.workers : std::vector<uint32_t>{0};
    // The axes in order, the last varying fastest.
    const size_t sizes[] = {walls.size(), workers.size(), g.screens.size(), g.budgets.size(), g.strips.size(),
                            g.balances.size(), g.lod.size(), g.balancing.size(), g.device_memory.size(), g.crowd.size()};
    uint64_t count = 1;
    for (size_t n : sizes) count *= n;
    if (count > kMaxPoints) failInput("study {}: its grid has {} points; at most {}", spec.name, count, kMaxPoints);
    std::vector<StudyPoint> points;
    for (uint64_t index = 0; index < count; ++index) {
        size_t at[std::size(sizes)];
        uint64_t rest = index;
        for (size_t a = std::size(sizes); a-- > 0;) {
            at[a] = size_t(rest % sizes[a]);
            rest /= sizes[a];
        }
        const std::string& wall = walls[at[0]];
        const std::string& screen = g.screens[at[2]];
        StudyPoint p;
        p.index = uint32_t(index);
        WallLayout layout;
        if (wall.empty()) {
            layout = wallForScreen(workers[at[1]], screen, "grid.screen");
        } else {
            const bool file = wall.ends_with(".json") || wall.find('/') != std::string::npos;
            if (file && g.screens.size() > 1) failInput("study {}: grid.screen and the wall file {} exclude each other", spec.name, wall);
            layout = wallFromOptions(wall, "", 0);
            if (!file) {
                auto [w, h] = parseExtent(screen, "grid.screen");
                layout.tile_width = w / layout.columns;
                layout.tile_height = h / layout.rows;
            }
        }
        p.run = headlessRun(layout, spec.frames, out_dir);
        WallRunOptions& run = p.run;
        p.workers = layout.workers();
        p.wall = wall.empty() ? fmt::format("{}x{}", layout.rows, layout.columns) : wall;
        p.screen = fmt::format("{}x{}", layout.screenWidth(), layout.screenHeight());
        p.lod = g.lod[at[6]];
        p.budget = p.lod ? g.budgets[at[3]] : "full";
        run.triangle_budget = parseTriangleBudget(p.budget, "grid.budget");
        p.strips = g.strips[at[4]];
        p.balancing = g.balancing[at[7]];
        p.balance = p.balancing ? g.balances[at[5]] : "even";
        run.balance.mode = parseBalanceMode(p.balance);
        run.balance.strip_count = p.strips;
        p.device_memory = g.device_memory[at[8]];
        if (!p.device_memory.empty()) run.device_memory = parseBytes(p.device_memory, "grid.device_memory");
        p.crowd = g.crowd[at[9]];
        run.balance_threads = spec.balance_threads;
        run.hang_timeout = std::chrono::seconds(spec.hang_timeout_s);
        run.timeout = std::max(run.timeout, run.hang_timeout * 2);
        validateWallRun(run);
        points.push_back(std::move(p));
    }
    return points;
}

}  // namespace tessera
