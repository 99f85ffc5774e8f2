# Static checks of deploy/ (no Docker engine needed). Exit code 77 = a tool is missing here -> ctest SKIP.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(RACKSCAN_DEPLOY_CHECK ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.py)
  foreach(check compose kustomize apt consistency runtime-libs selftest)
    add_test(NAME deploy_${check}_test
      COMMAND ${Python3_EXECUTABLE} ${RACKSCAN_DEPLOY_CHECK} --root ${CMAKE_CURRENT_SOURCE_DIR}/../..
              --bin-dir ${CMAKE_BINARY_DIR}/bin ${check})
    set_tests_properties(deploy_${check}_test PROPERTIES LABELS unit SKIP_RETURN_CODE 77 TIMEOUT 120)
  endforeach()
endif()
