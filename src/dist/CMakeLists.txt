# interp_dist: ranks under MPI (mpirun, srun) or one process: shares of work, results gathered on
# rank 0, the episode farm, errors agreed (core; Open MPI's C library when INTERP_MPI is on).
add_library(interp_dist STATIC cluster.cpp)
target_link_libraries(interp_dist PUBLIC interp_core PRIVATE CLI11::CLI11)
if(INTERP_MPI)
  target_link_libraries(interp_dist PRIVATE MPI::MPI_C)
  target_compile_definitions(interp_dist PRIVATE INTERP_HAVE_MPI)
endif()
