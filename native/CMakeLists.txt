# Native (C++) twins of the four pythonfmu FMUs. Driven by native/build.py (`make native`). The
# binaries do not depend on the robot: each FMU reads its variable table and its robot table from
# its resources/native/ at fmi2Instantiate, so one build serves every robot. A copy of this file
# and the sources ships in each FMU's sources/ folder, so the FMU can be rebuilt from it:
#
#   cmake -S sources -B build -DNATIVE_PREFIX=<prefix with pinocchio, boost, Eigen headers> \
#         && cmake --build build --target <Model>
#
# (pinocchio, boost and Eigen: `pip install pin cmeel-eigen` puts them under
# <site-packages>/cmeel.prefix; Debian's libpinocchio-dev / libeigen3-dev work too.)
cmake_minimum_required(VERSION 3.16)
project(space_robot_native CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

set(NATIVE_PREFIX "" CACHE PATH "prefix whose include/ holds pinocchio, boost and eigen3")
set(NATIVE_MODELS "Plant;Controller;Trajectory;Disturbance" CACHE STRING "FMUs to build")
option(NATIVE_SMALL_COLLECTION "instantiate pinocchio for the 10 joint types used, not all 25" ON)
option(NATIVE_BASE_SPHERICAL "base as JointModelTranslation + JointModelSphericalZYX" OFF)
set(NATIVE_PINOCCHIO "headers" CACHE STRING
    "headers: compile pinocchio's templates in; shared: link the wheel's libpinocchio_default.so")

set(SRC ${CMAKE_CURRENT_SOURCE_DIR}/src)
add_compile_options(-ffp-contract=off -fvisibility=hidden -fvisibility-inlines-hidden -Wall)
include_directories(${SRC} ${CMAKE_CURRENT_SOURCE_DIR}/include)
if(NATIVE_PREFIX)
  include_directories(SYSTEM ${NATIVE_PREFIX}/include ${NATIVE_PREFIX}/include/eigen3)
endif()

# pinocchio's own compile definitions (what its CMake config adds)
set(PINOCCHIO_DEFINITIONS BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
    BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
if(WIN32 AND NOT MSVC)  # pinocchio takes _WIN32 for MSVC: MinGW has no __FUNCSIG__
  list(APPEND PINOCCHIO_DEFINITIONS __FUNCSIG__=__PRETTY_FUNCTION__)
endif()

# The blocks' cores (no pinocchio) and the FMI layer (an object library: every FMU links all of
# its objects, the exported fmi2 functions are referenced by nothing else)
add_library(native_robot STATIC ${SRC}/core/robot.cpp)  # the robot table and its parameters
add_library(native_core STATIC ${SRC}/core/blocks.cpp)
add_library(native_fmi OBJECT ${SRC}/fmi/instance.cpp ${SRC}/fmi/fmi2_functions.cpp ${SRC}/fmi/variables.cpp)

# The one translation unit with pinocchio in it, shared by the Plant and the Controller
add_library(native_dynamics STATIC ${SRC}/core/dynamics.cpp)
target_compile_definitions(native_dynamics PRIVATE ${PINOCCHIO_DEFINITIONS}
    NATIVE_SMALL_COLLECTION=$<BOOL:${NATIVE_SMALL_COLLECTION}>
    NATIVE_BASE_SPHERICAL=$<BOOL:${NATIVE_BASE_SPHERICAL}>)
if(NATIVE_PINOCCHIO STREQUAL "shared")
  if(NATIVE_SMALL_COLLECTION)
    message(FATAL_ERROR "NATIVE_PINOCCHIO=shared needs NATIVE_SMALL_COLLECTION=OFF (the library is "
                        "instantiated for pinocchio's default joint collection)")
  endif()
  target_compile_definitions(native_dynamics PRIVATE PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)
  find_library(PINOCCHIO_LIBRARY pinocchio_default HINTS ${NATIVE_PREFIX}/lib REQUIRED)
  find_library(BOOST_SERIALIZATION_LIBRARY boost_serialization HINTS ${NATIVE_PREFIX}/lib REQUIRED)
  target_link_libraries(native_dynamics PUBLIC ${PINOCCHIO_LIBRARY} ${BOOST_SERIALIZATION_LIBRARY})
endif()
target_link_libraries(native_dynamics PUBLIC native_robot)
target_link_libraries(native_core PUBLIC native_dynamics)

if(WIN32)
  # MinGW-w64 (zig c++ -target x86_64-windows-gnu: native/cmake/zig-x86_64-windows-gnu.cmake, or a
  # MinGW GCC/Clang): the fmi2 functions are the only __declspec(dllexport) symbols (FMI2_Export),
  # so they are the DLL's only exports; -static links the C++ runtime in (no libstdc++/libc++ DLL);
  # --strip-all: no COFF symbol table (what strip does to the Linux .so in native/build.py)
  set(NATIVE_LINK_OPTIONS -static -Wl,--strip-all)
  set(NATIVE_EXE_LINK_OPTIONS -static)
  set(NATIVE_SUFFIX ".dll")
else()
  set(NATIVE_LINK_OPTIONS -static-libstdc++ -static-libgcc -Wl,--no-undefined -Wl,-Bsymbolic
      -Wl,--version-script=${SRC}/fmi/exports.map)
  set(NATIVE_EXE_LINK_OPTIONS -static-libstdc++ -static-libgcc)
  set(NATIVE_SUFFIX ".so")
endif()

foreach(model IN LISTS NATIVE_MODELS)
  string(TOLOWER ${model} block)
  add_library(${model} SHARED ${SRC}/models/${block}.cpp ${SRC}/fmi/model_info.cpp)
  target_compile_definitions(${model} PRIVATE NATIVE_MODEL_IDENTIFIER="${model}")
  target_link_libraries(${model} PRIVATE native_fmi native_core)
  target_link_options(${model} PRIVATE ${NATIVE_LINK_OPTIONS})
  set_target_properties(${model} PROPERTIES PREFIX "" OUTPUT_NAME ${model} SUFFIX ${NATIVE_SUFFIX}
                        BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN" LINK_DEPENDS ${SRC}/fmi/exports.map)
endforeach()

# The compiled floor: the fsmc-nominal closed loop with the same cores, no FMI (timed by
# verification/native_bench.py)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/floor/floor.cpp)
  add_executable(native_floor ${CMAKE_CURRENT_SOURCE_DIR}/floor/floor.cpp)
  target_link_libraries(native_floor PRIVATE native_core)
  target_link_options(native_floor PRIVATE ${NATIVE_EXE_LINK_OPTIONS})
  set_target_properties(native_floor PROPERTIES BUILD_RPATH "$ORIGIN")
  # the floor of any robot: the robot and start values of a set of native FMUs (robot_floor.cpp)
  add_executable(native_robot_floor ${CMAKE_CURRENT_SOURCE_DIR}/floor/robot_floor.cpp
                 ${SRC}/fmi/variables.cpp)
  target_link_libraries(native_robot_floor PRIVATE native_core)
  target_link_options(native_robot_floor PRIVATE ${NATIVE_EXE_LINK_OPTIONS})
endif()
