// Batch heap: malloc set up for a short process that loads, bakes and writes (the ikgraph CLI).
//
// On the VMs this project is measured on, a 4 KiB page fault costs 8-9 us, and most of a bake's
// page faults were malloc's arenas first touching fresh 4 KiB pages: reading a file and parsing its
// JSON, every input, on every thread. These two calls make a thread's allocations land on
// transparent huge pages instead, one fault per 2 MiB. They change malloc for the whole process,
// so a program calls them for itself; the runtime and graph libraries never do.
#pragma once

#include <cstddef>

namespace ikg {

// Before the process starts threads: malloc then serves blocks below 32 MiB from its arenas rather
// than from fresh mappings (M_MMAP_THRESHOLD), and keeps what is freed for reuse rather than
// returning it to the system (M_TRIM_THRESHOLD), so that what one task frees is what the next task
// on that thread reuses, already faulted in. Idempotent; nothing where malloc is not glibc's (or is
// a sanitizer's).
void configure_batch_heap();

// On the calling thread, after configure_batch_heap(): grows this thread's malloc arena by `bytes`
// (below 32 MiB) and advises them, from the first 2 MiB boundary, as transparent huge pages; the
// thread's next allocations are carved from them. A huge page is only faulted in, and counted in
// the process's memory, when first touched. Returns the bytes advised: 0 where huge pages or
// glibc's malloc are not available, or before configure_batch_heap().
std::size_t reserve_thread_heap(std::size_t bytes);

}  // namespace ikg
