#pragma once
// Faults injected on purpose, for the fault-isolation tests and launch/chaos: the ones that
// cannot be caused from outside the process. TESSERA_TEST_FAULT="RANK:FRAME:KIND[,...]" makes
// the first incarnation of worker RANK, at the start of frame FRAME,
//   device-lost  fail a Vulkan call with VK_ERROR_DEVICE_LOST (as a reset GPU would)
//   abort        call abort()
//   hang         stop making progress without dying (as a hung device would)
// Restarted incarnations are spared, so the worker comes back. Unset: nothing happens.

#include <cstdint>

namespace tessera {

void injectTestFault(uint32_t rank, uint32_t incarnation, uint64_t frame);

}  // namespace tessera
