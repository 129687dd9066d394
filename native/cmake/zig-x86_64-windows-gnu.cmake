# CMake toolchain file: cross-compile the native FMUs for win64 (x86_64-windows-gnu: MinGW-w64
# headers and UCRT, LLVM libc++ linked statically) with zig's bundled clang, as on PyPI's
# `ziglang` wheel (pip install 'space-robot-fmi[cross]'). native/cross.py (make native-win64) uses it:
#
#   cmake -S sources -B build-win64 -DCMAKE_TOOLCHAIN_FILE=$PWD/sources/cmake/zig-x86_64-windows-gnu.cmake \
#         -DZIG=<site-packages>/ziglang/zig -DNATIVE_PREFIX=<site-packages>/cmeel.prefix ...
#
# ZIG is the zig executable (else $ENV{ZIG}, else zig on PATH). CMake wants one executable for the
# archiver, so `zig ar` / `zig ranlib` get two-line wrapper scripts in the build tree.
set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR AMD64)

if(NOT ZIG)
  if(DEFINED ENV{ZIG})
    set(ZIG "$ENV{ZIG}")
  else()
    find_program(ZIG zig)
  endif()
endif()
if(NOT ZIG OR NOT EXISTS "${ZIG}")
  message(FATAL_ERROR "zig not found: pip install ziglang and pass -DZIG=<site-packages>/ziglang/zig")
endif()
if(NOT ZIG_WRAPPERS)
  set(ZIG_WRAPPERS "${CMAKE_BINARY_DIR}/zig-wrappers")
endif()
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES ZIG ZIG_WRAPPERS)  # the same in try_compile

foreach(tool ar ranlib)
  set(wrapper "${ZIG_WRAPPERS}/zig-${tool}")
  set(text "#!/bin/sh\nexec \"${ZIG}\" ${tool} \"$@\"\n")
  if(EXISTS "${wrapper}")
    file(READ "${wrapper}" old)
  else()
    set(old "")
  endif()
  if(NOT old STREQUAL text)
    file(WRITE "${wrapper}.tmp" "${text}")
    file(CHMOD "${wrapper}.tmp" PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
         GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    file(RENAME "${wrapper}.tmp" "${wrapper}")
  endif()
endforeach()

set(CMAKE_CXX_COMPILER "${ZIG}" c++ -target x86_64-windows-gnu)
set(CMAKE_C_COMPILER "${ZIG}" cc -target x86_64-windows-gnu)
set(CMAKE_AR "${ZIG_WRAPPERS}/zig-ar" CACHE FILEPATH "zig ar" FORCE)
set(CMAKE_RANLIB "${ZIG_WRAPPERS}/zig-ranlib" CACHE FILEPATH "zig ranlib" FORCE)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
