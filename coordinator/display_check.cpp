#include "display_check.h"

#include <xcb/xcb.h>

#include <cstdlib>
#include <set>
#include <string>

#include "util/error.h"

namespace tessera {

void checkDisplaysReachable(const WallLayout& wall, bool across_machines)
{
    std::set<std::string> displays;
    // A tile on another machine (an MPI wall) opens its display there; its worker says so
    // if it cannot.
    for (uint32_t t = 0; t < wall.tiles(); ++t)
        if (!across_machines || wall.windowOf(t).host.empty()) displays.insert(wall.windowOf(t).display);
    for (const std::string& display : displays) {
        const char* env = std::getenv("DISPLAY");
        if (display.empty() && (!env || !*env)) failInput("--display x11: DISPLAY is not set and the wall names no display");
        xcb_connection_t* connection = xcb_connect(display.empty() ? nullptr : display.c_str(), nullptr);
        bool broken = xcb_connection_has_error(connection) != 0;
        xcb_disconnect(connection);
        if (broken) failInput("--display x11: cannot open X display '{}'", display.empty() ? std::string(env) : display);
    }
}

}  // namespace tessera
