# Model (the closed form and the general rigid-body tree), plant, scenario, integration,
# metrics, the discretization check (dt, dt/2, dt/4 in threads): Eigen and Boost.Odeint
# (headers) only.
add_library(amsim_sim STATIC
  model.cpp
  planar_arm.cpp
  rigid_body_tree.cpp
  tree_model.cpp
  vehicle_model.cpp
  reference.cpp
  disturbance.cpp
  scenario.cpp
  plant.cpp
  actuators.cpp
  integrator.cpp
  simulation.cpp
  metrics.cpp
  runner.cpp
  convergence.cpp)
target_include_directories(amsim_sim PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(amsim_sim PUBLIC amsim_core amsim_control Eigen3::Eigen Boost::headers Threads::Threads)
