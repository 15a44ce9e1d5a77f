# The container image's entry script, health check, staged dashboard and DDS profile,
# tested without Docker (docs/deploy.md): the real amsim binary, `fastdds discovery` and
# `amsim dds-echo` on loopback, plus static checks of docker/Dockerfile and compose.yaml.
find_program(AMSIM_FASTDDS_CLI fastdds REQUIRED)
add_test(NAME docker_entrypoint
         COMMAND /usr/bin/python3 -m unittest -v test_entrypoint
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(docker_entrypoint PROPERTIES
  ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>;AMSIM_SOURCE_DIR=${PROJECT_SOURCE_DIR};AMSIM_FASTDDS=${AMSIM_FASTDDS_CLI};PYTHONDONTWRITEBYTECODE=1"
  TIMEOUT 240 LABELS "e2e;dds;docker")
