// tessera-worker: one per GPU, started by the coordinator (`tessera render`), never by hand.
#include <csignal>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "util/logging.h"
#include "wall_worker.h"

int main(int argc, char** argv)
{
    tessera::tuneMallocForRendering();
    // Ctrl-C reaches the whole process group; the coordinator handles it and stops us.
    std::signal(SIGINT, SIG_IGN);
    CLI::App app{"Tessera worker process (started by `tessera render`)"};
    std::string control, log_level = "info";
    uint32_t rank = 0, incarnation = 0, coordinator = 0;
    app.add_option("--control", control, "The run's control segment")->required();
    app.add_option("--rank", rank, "This worker's index")->required();
    app.add_option("--incarnation", incarnation, "Which process of this rank it is (0, then one more per restart)")->required();
    app.add_option("--coordinator", coordinator, "The coordinator's process id")->required();
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off");
    try {
        app.parse(argc, argv);
        tessera::initLogging(fmt::format("worker {}", rank), log_level);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const std::exception& e) {
        fmt::print(stderr, "tessera-worker: error: {}\n", e.what());
        return tessera::kWorkerExitBadInput;
    }
    return tessera::runWallWorker(control, rank, incarnation, coordinator);
}
