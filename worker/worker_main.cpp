// tessera-worker: one per GPU, never started by hand: a wall worker started by the coordinator
// (`tessera render`: --control, --rank, --incarnation), a wall worker started by mpirun as an
// MPI rank (`tessera render --transport mpi`: --mpi) or a render service for the benches (--serve).
#include <csignal>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "render_service_worker.h"
#include "util/logging.h"
#include "mpi_worker_link.h"
#include "shm_worker_link.h"
#include "wall/run_control.h"

int main(int argc, char** argv)
{
    tessera::tuneMallocForRendering();
    // Ctrl-C reaches the whole process group; the coordinator handles it and stops us.
    std::signal(SIGINT, SIG_IGN);
    CLI::App app{"Tessera worker process (started by `tessera render` and the benches)"};
    std::string control, serve, log_level = "info";
    bool mpi = false;
    uint32_t rank = 0, incarnation = 0, coordinator = 0;
    CLI::Option* control_option = app.add_option("--control", control, "The wall run's control segment");
    app.add_option("--serve", serve, "The render service's segment (the benches)")->excludes(control_option);
    app.add_option("--rank", rank, "This worker's index")->needs(control_option);
    app.add_option("--incarnation", incarnation, "Which process of this rank it is (0, then one more per restart)")->needs(control_option);
    app.add_flag("--mpi", mpi, "An MPI rank of a wall across machines (world rank 0 is `tessera render --transport mpi`)")
        ->excludes(control_option);
    app.add_option("--coordinator", coordinator, "The coordinator's process id (with --control or --serve)");
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off");
    try {
        app.parse(argc, argv);
        if (mpi) {
            if (!serve.empty()) throw CLI::ValidationError("--mpi", "excludes --serve");
            tessera::initLogging("worker", log_level);  // the level checked before MPI starts
            return tessera::runMpiWallWorker(log_level);
        }
        if (control.empty() && serve.empty()) throw CLI::RequiredError("--control, --serve or --mpi");
        if (coordinator == 0) throw CLI::RequiredError("--coordinator");
        tessera::initLogging(serve.empty() ? fmt::format("worker {}", rank) : std::string("render worker"), log_level);
    } catch (const CLI::ParseError& e) {
        // --help exits 0; anything else is bad input, as for tessera.
        return app.exit(e) == 0 ? 0 : tessera::kWorkerExitBadInput;
    } catch (const std::exception& e) {
        fmt::print(stderr, "tessera-worker: error: {}\n", e.what());
        return tessera::kWorkerExitBadInput;
    }
    if (!serve.empty()) return tessera::runRenderService(serve, coordinator);
    return tessera::runShmWallWorker(control, rank, incarnation, coordinator);
}
