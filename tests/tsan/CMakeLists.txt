# The tsan build: the transport's tests with threads standing in for processes, under
# ThreadSanitizer (it sees races between the threads of one process, not between processes).
find_package(GTest REQUIRED)
foreach(name transport_test shared_segment_test)
  add_executable(${name} ../${name}.cpp tsan_main.cpp)
  target_include_directories(${name} PRIVATE ..)
  target_link_libraries(${name} PRIVATE tessera_transport GTest::gtest)
  add_test(NAME ${name} COMMAND ${name})
endforeach()
target_sources(transport_test PRIVATE ../transport_scenarios.cpp)
