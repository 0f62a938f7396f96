#pragma once
// `tessera-worker --serve SEGMENT`: the worker side of the render service
// (wall/render_service.h). Maps the coordinator's scene, opens the device and draws the frames
// it is asked for until it is told to stop or the coordinator goes away.

#include <cstdint>
#include <string>

namespace tessera {

// Returns the process exit code (kWorkerExit*, wall/run_control.h). Never throws.
int runRenderService(const std::string& segment, uint32_t coordinator_pid);

}  // namespace tessera
