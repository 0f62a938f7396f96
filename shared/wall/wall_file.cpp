#include "wall/wall_file.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "transport/membership.h"
#include "util/error.h"
#include "util/file.h"
#include "util/json_error.h"

namespace tessera {

namespace {

using Json = nlohmann::json;
constexpr uint64_t kMaxFileBytes = 1ull << 20;
constexpr int64_t kMaxBezel = 65536;

[[noreturn]] void fail(const std::string& name, std::string_view problem)
{
    std::string message = name + ": " + std::string(problem);
    // One line for the user, whatever the file held.
    std::replace_if(message.begin(), message.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }, ' ');
    throw InputError(message);
}

std::string shortText(const Json& value)
{
    std::string text = value.dump();
    return text.size() <= 40 ? text : text.substr(0, 37) + "...";
}

int64_t integer(const Json& value, const std::string& what, int64_t lo, int64_t hi, const std::string& name)
{
    if (!value.is_number_integer()) fail(name, fmt::format("{} must be a whole number, got {}", what, shortText(value)));
    int64_t v = value.is_number_unsigned() && value.get<uint64_t>() > uint64_t(INT64_MAX) ? INT64_MAX : value.get<int64_t>();
    if (v < lo || v > hi) fail(name, fmt::format("{} is {}, outside [{}, {}]", what, v, lo, hi));
    return v;
}

std::pair<int64_t, int64_t> pair(const Json& value, const std::string& what, int64_t lo, int64_t hi, const std::string& name)
{
    if (!value.is_array() || value.size() != 2) fail(name, fmt::format("{} must be [a, b], got {}", what, shortText(value)));
    return {integer(value[0], what, lo, hi, name), integer(value[1], what, lo, hi, name)};
}

}  // namespace

bool validDisplayName(std::string_view name)
{
    if (name.empty()) return true;
    size_t colon = name.rfind(':');
    if (colon == std::string_view::npos) return false;
    std::string_view host = name.substr(0, colon), rest = name.substr(colon + 1);
    for (char c : host)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' || c == '/' || c == ':')) return false;
    size_t dot = rest.find('.');
    std::string_view display = rest.substr(0, dot), screen = dot == std::string_view::npos ? std::string_view() : rest.substr(dot + 1);
    auto digits = [](std::string_view s) {
        return !s.empty() && s.size() <= 6 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
    };
    return digits(display) && (dot == std::string_view::npos || digits(screen));
}

bool validHostName(std::string_view name)
{
    if (name.empty() || name.size() > 63 || name.front() == '-') return false;
    return std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_';
    });
}

WallLayout parseWallFile(std::string_view text, const std::string& name)
{
    Json root;
    try {
        root = Json::parse(text);
    } catch (const Json::exception& e) {
        fail(name, "not valid JSON: " + jsonErrorText(e));
    }
    if (!root.is_object()) fail(name, "expected a JSON object with \"rows\", \"columns\" and \"tile\"");
    for (const auto& [key, value] : root.items())
        if (key != "rows" && key != "columns" && key != "tile" && key != "bezel" && key != "tiles")
            fail(name, fmt::format("unknown field \"{}\"", key));
    for (const char* key : {"rows", "columns", "tile"})
        if (!root.contains(key)) fail(name, fmt::format("\"{}\" is missing", key));

    WallLayout wall;
    wall.rows = uint32_t(integer(root["rows"], "\"rows\"", 1, kMaxRanks, name));
    wall.columns = uint32_t(integer(root["columns"], "\"columns\"", 1, kMaxRanks, name));
    if (wall.tiles() > kMaxRanks) fail(name, fmt::format("{}x{} makes {} tiles; a wall has at most {}", wall.rows, wall.columns, wall.tiles(), kMaxRanks));
    auto [w, h] = pair(root["tile"], "\"tile\"", kMinTileSide, kMaxTileSide, name);
    wall.tile_width = uint32_t(w);
    wall.tile_height = uint32_t(h);
    if (root.contains("bezel")) {
        const Json& bezel = root["bezel"];
        if (bezel.is_array() && bezel.size() == 2)
            for (const Json& b : bezel)
                if (b.is_number() && b.get<double>() < 0) fail(name, fmt::format("\"bezel\" {} is negative", shortText(bezel)));
        auto [bx, by] = pair(bezel, "\"bezel\"", 0, kMaxBezel, name);
        wall.bezel_x = uint32_t(bx);
        wall.bezel_y = uint32_t(by);
    }
    if (wall.screenWidth64() > kMaxTileSide * uint64_t(kMaxRanks) || wall.screenHeight64() > kMaxTileSide * uint64_t(kMaxRanks))
        fail(name, "the wall is too large");

    if (root.contains("tiles")) {
        const Json& tiles = root["tiles"];
        if (!tiles.is_array()) fail(name, fmt::format("\"tiles\" must be an array, got {}", shortText(tiles)));
        if (tiles.size() != wall.tiles())
            fail(name, fmt::format("\"tiles\" has {} entries for a {}x{} wall of {} tiles", tiles.size(), wall.rows, wall.columns,
                                   wall.tiles()));
        for (size_t t = 0; t < tiles.size(); ++t) {
            const Json& tile = tiles[t];
            std::string where = fmt::format("tile {}", t);
            if (!tile.is_object()) fail(name, fmt::format("{}: expected an object, got {}", where, shortText(tile)));
            for (const auto& [key, value] : tile.items())
                if (key != "display" && key != "position" && key != "host")
                    fail(name, fmt::format("{}: unknown field \"{}\"", where, key));
            TileWindow window = wall.windowOf(uint32_t(t));
            if (tile.contains("display")) {
                if (!tile["display"].is_string()) fail(name, fmt::format("{}: \"display\" must be a string", where));
                window.display = tile["display"].get<std::string>();
                if (window.display.size() >= 64 || !validDisplayName(window.display))
                    fail(name, fmt::format("{}: \"{}\" is not an X display name such as :0 or host:0.1", where, window.display));
            }
            if (tile.contains("host")) {
                if (!tile["host"].is_string()) fail(name, fmt::format("{}: \"host\" must be a string", where));
                window.host = tile["host"].get<std::string>();
                if (!validHostName(window.host)) fail(name, fmt::format("{}: \"{}\" is not a host name", where, window.host));
            }
            if (tile.contains("position")) {
                // X window positions are 16-bit.
                auto [x, y] = pair(tile["position"], where + " \"position\"", -32768, 32767, name);
                window.x = int32_t(x);
                window.y = int32_t(y);
            }
            wall.windows.push_back(window);
        }
        // Two windows of one display (of one machine) must not cover each other.
        for (uint32_t a = 0; a < wall.tiles(); ++a)
            for (uint32_t b = a + 1; b < wall.tiles(); ++b) {
                const TileWindow &wa = wall.windows[a], &wb = wall.windows[b];
                if (wa.display != wb.display || wa.host != wb.host) continue;
                bool apart = int64_t(wa.x) + wall.tile_width <= wb.x || int64_t(wb.x) + wall.tile_width <= wa.x ||
                             int64_t(wa.y) + wall.tile_height <= wb.y || int64_t(wb.y) + wall.tile_height <= wa.y;
                if (!apart)
                    fail(name, fmt::format("the windows of tiles {} and {} overlap on display '{}'{}", a, b,
                                           wa.display.empty() ? "$DISPLAY" : wa.display, wa.host.empty() ? "" : " of " + wa.host));
            }
    }
    return wall;
}

WallLayout loadWallFile(const std::filesystem::path& file)
{
    std::string text = readSmallFile(file, kMaxFileBytes, "wall file");
    return parseWallFile(text, file.string());
}

}  // namespace tessera
