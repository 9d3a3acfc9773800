#pragma once

// Whether this test binary runs under AddressSanitizer (gcc defines __SANITIZE_ADDRESS__, clang
// answers __has_feature). Tests that bound wall-clock time or memory use need the plain build.

namespace dloplan::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif

}  // namespace dloplan::test
