// IKG_AVX2_CLONES: a hot function compiled twice, for AVX2 and for any x86-64, chosen at load.
#pragma once

// The choice is made by an ifunc resolver the dynamic loader runs before main; ThreadSanitizer
// instruments the resolver too, and it crashes there, before the sanitizer is set up: a TSan
// build takes the portable version only.
#if defined(__SANITIZE_THREAD__)
#define IKG_AVX2_CLONES
#else
#define IKG_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#endif
