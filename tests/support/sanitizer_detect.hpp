// Which sanitizer this translation unit is built with, for GCC (__SANITIZE_*__) and clang
// (__has_feature; clang 14 does not define __SANITIZE_ADDRESS__). Tests use it to turn off
// malloc interposition (ASan, TSan and MSan interpose malloc themselves) and to shorten loops
// that TSan slows down by an order of magnitude.
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define PROXGUARD_TEST_ASAN 1
#endif
#if defined(__SANITIZE_THREAD__)
#define PROXGUARD_TEST_TSAN 1
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#ifndef PROXGUARD_TEST_ASAN
#define PROXGUARD_TEST_ASAN 1
#endif
#endif
#if __has_feature(thread_sanitizer)
#ifndef PROXGUARD_TEST_TSAN
#define PROXGUARD_TEST_TSAN 1
#endif
#endif
#if __has_feature(memory_sanitizer)
#define PROXGUARD_TEST_MSAN 1
#endif
#endif

#ifndef PROXGUARD_TEST_ASAN
#define PROXGUARD_TEST_ASAN 0
#endif
#ifndef PROXGUARD_TEST_TSAN
#define PROXGUARD_TEST_TSAN 0
#endif
#ifndef PROXGUARD_TEST_MSAN
#define PROXGUARD_TEST_MSAN 0
#endif

/// True when malloc is interposed by a sanitizer runtime (our own counting hooks must stay off).
#define PROXGUARD_TEST_MALLOC_INTERPOSED (PROXGUARD_TEST_ASAN || PROXGUARD_TEST_TSAN || PROXGUARD_TEST_MSAN)
