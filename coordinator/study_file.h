#pragma once
// `tessera study FILE.json`: a scaling study described in a file. The file names a scene, a
// camera path and a grid of settings; every point of the grid is a wall run, repeated. The
// file is checked whole, with one-line errors naming the key, before anything runs.
//
//   {
//     "name": "breakdown-by-workers",        required: [a-z0-9-], names the output
//     "description": "...",
//     "scene": "plant",                      as render --scene (default plant)
//     "path": "walkthrough",                 or a camera path file, relative to the study file
//     "frames": 1200,                        frames a run; the walkthrough is made this long
//     "skip_frames": 2,                      warm-up frames left out of the measurements
//     "repeats": 3,                          runs of every point, interleaved
//     "raster_threads": 0,                   lavapipe's LP_NUM_THREADS per worker (0: one core
//                                            each); omitted: the environment's
//     "balance_threads": 1,                  threads per worker for load balancing
//     "hang_timeout": 60,                    seconds without a heartbeat before a worker is hung (as
//                                            --hang-timeout; a study's slow points are not faults)
//     "grid": {                              every combination of these is a point
//       "workers": [1, 2, 4],                worker processes on the squarest wall of them
//       "wall": ["2x2", "walls/x.json"],     or walls, as render --wall (not with "workers")
//       "screen": ["1920x1080"],             the screen the tiles share (not with wall files)
//       "budget": ["2M", "full"],            N, as render --budget
//       "strips": [2048], "balance": ["lookahead"],
//       "lod": [true, false],                false: full detail whatever "budget" says
//       "balancing": [true, false],          false: the screen split evenly ("balance": even)
//       "device_memory": ["256M", ""],       per worker; "": what the device reports
//       "crowd": [0, 5000, 30000]            animated instances on the scene's ground (render --crowd)
//     },
//     "characters": "biped,spider",          the crowd's, as render --characters (default: all built-in)
//     "camera": "EX,EY,EZ,TX,TY,TZ",         one fixed camera instead of "path" (as render --camera)
//     "quick": {"frames": 40, "repeats": 1, "grid": {...}},   the quick version's changes
//     "plot": {...}                          for the plot script (launch/studies/plot.py)
//   }

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "wall_run.h"

namespace tessera {

struct StudyGrid {
    std::vector<uint32_t> workers{1};
    std::vector<std::string> walls;  // empty: the squarest wall of each `workers`
    std::vector<std::string> screens{"1920x1080"};
    std::vector<std::string> budgets{"2000000"};
    std::vector<uint32_t> strips{2048};
    std::vector<std::string> balances{"lookahead"};
    std::vector<bool> lod{true};
    std::vector<bool> balancing{true};
    std::vector<std::string> device_memory{""};
    std::vector<uint32_t> crowd{0};
};

struct StudySpec {
    std::string name;
    std::string description;
    std::string scene = "plant";
    std::string path = "walkthrough";  // or a file (made absolute)
    std::string camera;                // a fixed camera instead of the path
    std::string characters;            // the crowd's (empty: every built-in one)
    uint64_t frames = 300;
    uint64_t skip_frames = 2;
    uint32_t repeats = 3;
    int32_t raster_threads = -1;  // -1: leave LP_NUM_THREADS as the environment has it
    uint32_t balance_threads = 1;
    uint32_t hang_timeout_s = 60;
    StudyGrid grid;
    std::string plot_json = "{}";  // the "plot" object as written, for the plot script
    std::string canonical;         // the spec as run (quick applied), to tell studies apart on resume
};

// One point of the grid: its settings as the results name them, and the run they make.
struct StudyPoint {
    uint32_t index = 0;
    uint32_t workers = 1;
    std::string wall;          // "RxC" or the wall file
    std::string screen;        // "WxH"
    std::string budget;        // as written ("full" with lod off)
    uint32_t strips = 0;
    std::string balance;       // the mode run ("even" with balancing off)
    bool lod = true;
    bool balancing = true;
    std::string device_memory; // as written; "" for the device's
    uint32_t crowd = 0;        // instances (run.crowd and run.crowd_spec are set by the runner)
    WallRunOptions run;        // out_dir, frames and save_frames are set by the runner
};

// Reads and checks the file; `quick` applies its "quick" object. Throws InputError.
StudySpec loadStudyFile(const std::filesystem::path& file, bool quick);

// The grid's points in order (the last key varies fastest), each run validated.
std::vector<StudyPoint> expandStudy(const StudySpec& spec, const std::string& out_dir);

}  // namespace tessera
