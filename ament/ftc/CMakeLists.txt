# The ament package `ftc`: the node binaries of the repository's Cargo
# workspace (two levels up), built by cargo and installed where `ros2 run ftc
# NODE` looks (<prefix>/lib/ftc/), with the shipped assets and default policy
# in <prefix>/share/ftc/, where the installed binaries look for them
# (core/src/assets.rs). `colcon build` builds it as any ament_cmake package;
# scripts/build-ros-package.sh builds it into a venv of the PyPI wheels.
cmake_minimum_required(VERSION 3.16)
project(ftc NONE)

find_package(ament_cmake REQUIRED)

set(FTC_WORKSPACE "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "the ftc Cargo workspace")
set(FTC_CARGO_TARGET_DIR "${CMAKE_CURRENT_BINARY_DIR}/cargo" CACHE PATH
  "cargo's target dir (the workspace's target/ reuses a build there)")
# `--workspace --bins --examples` is the feature set of `cargo test
# --workspace`: with it, a target/ built by the tests only links here.
set(FTC_CARGO_ARGS "--workspace;--bins" CACHE STRING "what cargo builds (a CMake list)")
find_program(CARGO cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin" REQUIRED)

set(FTC_EXECUTABLES panda_sim ik_baseline ppo_policy ftc_composed ftc_recorder ftc)
set(FTC_BUILT "")
foreach(exe IN LISTS FTC_EXECUTABLES)
  list(APPEND FTC_BUILT "${FTC_CARGO_TARGET_DIR}/release/${exe}")
endforeach()

add_custom_target(ftc_cargo_build ALL
  COMMAND "${CARGO}" build --release --locked ${FTC_CARGO_ARGS}
          --target-dir "${FTC_CARGO_TARGET_DIR}"
  WORKING_DIRECTORY "${FTC_WORKSPACE}"
  COMMENT "cargo build --release: the ftc node binaries"
  USES_TERMINAL
  VERBATIM)

install(PROGRAMS ${FTC_BUILT} DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY "${FTC_WORKSPACE}/assets/" DESTINATION share/${PROJECT_NAME}/assets)
install(FILES "${FTC_WORKSPACE}/policies/default.onnx" "${FTC_WORKSPACE}/policies/default.json"
  DESTINATION share/${PROJECT_NAME}/policies)

ament_package()
