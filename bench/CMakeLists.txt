# Benchmarks: programs that print measurements beside the machine's floors. Not tests.
add_executable(bench_checkpoint checkpoint.cpp)
target_link_libraries(bench_checkpoint PRIVATE interp_model)
set_target_properties(bench_checkpoint PROPERTIES OUTPUT_NAME checkpoint)

add_executable(bench_projection projection.cpp)
target_link_libraries(bench_projection PRIVATE interp ${BLAS_LIBRARIES})
set_target_properties(bench_projection PROPERTIES OUTPUT_NAME projection)

add_executable(bench_search search.cpp)
target_link_libraries(bench_search PRIVATE interp)
set_target_properties(bench_search PROPERTIES OUTPUT_NAME search)

foreach(b bench_checkpoint bench_projection bench_search)
  target_include_directories(${b} PRIVATE ${PROJECT_SOURCE_DIR})
endforeach()

add_executable(bench_engine engine.cpp)
target_link_libraries(bench_engine PRIVATE interp_model ${BLAS_LIBRARIES})
set_target_properties(bench_engine PROPERTIES OUTPUT_NAME engine)
target_include_directories(bench_engine PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_ui ui.cpp)
target_link_libraries(bench_ui PRIVATE interp_ui)
set_target_properties(bench_ui PROPERTIES OUTPUT_NAME ui)
target_include_directories(bench_ui PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_sim sim.cpp)
target_link_libraries(bench_sim PRIVATE interp_sim)
set_target_properties(bench_sim PROPERTIES OUTPUT_NAME sim)
target_include_directories(bench_sim PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_train train.cpp)
target_link_libraries(bench_train PRIVATE interp_policy ${BLAS_LIBRARIES})
set_target_properties(bench_train PROPERTIES OUTPUT_NAME train)
target_include_directories(bench_train PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_policy_step policy_step.cpp)
target_link_libraries(bench_policy_step PRIVATE interp_vla ${BLAS_LIBRARIES})
set_target_properties(bench_policy_step PROPERTIES OUTPUT_NAME policy_step)
target_include_directories(bench_policy_step PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_openvla_step openvla_step.cpp)
target_link_libraries(bench_openvla_step PRIVATE interp_vla ${BLAS_LIBRARIES})
set_target_properties(bench_openvla_step PROPERTIES OUTPUT_NAME openvla_step)
target_include_directories(bench_openvla_step PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_steer_step steer_step.cpp)
target_link_libraries(bench_steer_step PRIVATE interp_steer)
set_target_properties(bench_steer_step PROPERTIES OUTPUT_NAME steer_step)
target_include_directories(bench_steer_step PRIVATE ${PROJECT_SOURCE_DIR})

add_executable(bench_scale_model scale_model.cpp)
target_link_libraries(bench_scale_model PRIVATE interp_dist interp CLI11::CLI11)
set_target_properties(bench_scale_model PROPERTIES OUTPUT_NAME scale_model)
target_include_directories(bench_scale_model PRIVATE ${PROJECT_SOURCE_DIR})

# Every benchmark takes --help and refuses an option it does not know (CLI11).
foreach(b bench_checkpoint bench_projection bench_search bench_engine bench_ui bench_sim bench_train bench_policy_step bench_openvla_step
    bench_steer_step)
  target_link_libraries(${b} PRIVATE CLI11::CLI11)
endforeach()
