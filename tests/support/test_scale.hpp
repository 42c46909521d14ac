// tests/support/test_scale.hpp: how many frames a statistical test runs in this build.
//
// The sanitizer build runs every test ~5x slower than the dev build; its job is memory and
// undefined-behaviour errors, which a few frames of each kind find as well as hundreds. The
// statistics (rates, medians) are asserted on the dev build's full counts.
#pragma once

#include <algorithm>

namespace lvmagp::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitizedBuild = true;
#else
inline constexpr bool kSanitizedBuild = false;
#endif

// `n` in the dev build, a fifth of it (at least `floor`) under the sanitizers.
constexpr int frames_for_build(int n, int floor = 1) {
  return kSanitizedBuild ? std::max(floor, n / 5) : n;
}

}  // namespace lvmagp::testing
