#pragma once
// Asks the kernel to back a large buffer with huge pages where it can (Linux with transparent
// huge pages in "madvise" mode): touching hundreds of MiB one 4 KiB page fault at a time costs
// more than copying the data. Only a hint, given before the buffer is first written; buffers
// under 8 MiB are left alone.

#include <cstddef>

namespace tessera {

void adviseHugePages(const void* data, size_t size);

}  // namespace tessera
