# The fleet benchmark: N machine sites and M stations on one domain, one
# process and one participant each (the binary starts itself as each child).
add_executable(bench_fleet bench_fleet.cpp fleet_options.cpp fleet_children.cpp fleet_proc.cpp fleet_report.cpp)
target_link_libraries(bench_fleet PRIVATE telemill::link nlohmann_json::nlohmann_json telemill::options)
