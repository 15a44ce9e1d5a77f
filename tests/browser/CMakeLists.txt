# The dashboard's tests: node's test runner over web/test (data handling, no browser) and
# the browser test (Debian's chromium through npm playwright-core against a real
# `amsim serve`). Both need node; scripts/bootstrap installs chromium and web/node_modules.
find_program(NODE_EXECUTABLE NAMES node nodejs)
if(NOT NODE_EXECUTABLE)
  message(WARNING "node not found: the dashboard tests are not registered")
  return()
endif()

add_test(NAME web_unit
         COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/web/test/
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
set_tests_properties(web_unit PROPERTIES TIMEOUT 60 LABELS "unit;web")

# A browser test: node's runner over one tests/browser/<name>.test.mjs against the built
# amsim, one chromium at a time (it needs most of a core, and timing-sensitive tests share
# them). Screenshots, the exported CSV/JSON and chromium's profile stay in the build tree.
function(amsim_browser_test name timeout)
  add_test(NAME browser_${name}
           COMMAND ${CMAKE_COMMAND} -E env
                   AMSIM_BIN=$<TARGET_FILE:amsim>
                   AMSIM_ARTIFACTS=${CMAKE_BINARY_DIR}/browser-artifacts
                   ${NODE_EXECUTABLE} --test --test-concurrency=1
                   ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_${name} PROPERTIES TIMEOUT ${timeout} LABELS "e2e;browser" RESOURCE_LOCK chromium
                       ${ARGN})
endfunction()

# The dashboard, alone: its timing checks (reconnect, recovery) are about the page, not about
# sharing two cores with the fuzz target's clang build.
amsim_browser_test(dashboard 240 RUN_SERIAL TRUE)
# The study page (a grid and a Monte Carlo study from the form, their plots read back from
# the canvases, a cell opening its run's session, the CSV, errors at their fields) and the
# sessions list's paging, search and filters, each on a server of its own.
amsim_browser_test(studies 300)
amsim_browser_test(sessions_list 180)
# The 3D view drawn from a session's vehicle description (docs/api.md), and a malformed one
# refused naming its field.
amsim_browser_test(vehicle_view 120)
# The real Foxglove Studio 1.48 web app (tests/foxglove-app/, from npm through
# scripts/bootstrap --test) against a live session and an ended run. Its 56 MB bundle takes
# tens of seconds to parse: a long timeout.
amsim_browser_test(foxglove_app 600)
