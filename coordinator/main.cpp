// tessera: the coordinator's command line.
#include <filesystem>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bench_command.h"
#include "export_command.h"
#include "info_command.h"
#include "prep_command.h"
#include "render_command.h"
#include "study_command.h"
#include "util/error.h"
#include "util/logging.h"
#include "mpi_wall_run.h"
#include "wall_run.h"

namespace {

// The command's exit code; every failure is one line on stderr.
int runCommand(CLI::App& app, int argc, char** argv)
{
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        fmt::print(stderr, "tessera: error: {} (see tessera --help)\n", e.what());
        return tessera::kExitBadInput;
    } catch (const tessera::InputError& e) {
        fmt::print(stderr, "tessera: error: {}\n", e.what());
        return tessera::kExitBadInput;
    } catch (const tessera::DeviceError& e) {
        fmt::print(stderr, "tessera: device error: {}\n", e.what());
        return tessera::kExitDevice;
    } catch (const std::filesystem::filesystem_error& e) {
        // A path the user gave that the system refuses (too long, not allowed, ...).
        fmt::print(stderr, "tessera: error: {}: {}\n", e.path1().string(), e.code().message());
        return tessera::kExitBadInput;
    } catch (const tessera::Interrupted&) {
        fmt::print(stderr, "tessera: interrupted\n");
        return 130;
    } catch (const std::exception& e) {
        fmt::print(stderr, "tessera: error: {}\n", e.what());
        return tessera::kExitFault;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv)
{
    tessera::tuneMallocForRendering();
    CLI::App app{"Tessera: real-time rendering of extremely complex scenes on a multi-GPU display wall"};
    app.require_subcommand(1);
    std::string log_level = "info";
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off");
    app.parse_complete_callback([&] { tessera::initLogging("tessera", log_level); });
    tessera::addInfoCommand(app);
    tessera::addPrepCommand(app);
    tessera::addRenderCommand(app);
    tessera::addBenchCommand(app);
    tessera::addExportCommand(app);
    tessera::addStudyCommand(app);
    const int code = runCommand(app, argc, argv);
    // An MPI run ends with MPI_Finalize, or when it failed, MPI_Abort: every rank stops with it.
    tessera::endMpiJob(code);
    return code;
}
