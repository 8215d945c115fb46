# `colcon build` from the repository root builds both packages, in dependency order:
# seal_monitor_msgs (msg/, ament_cmake) and then seal_monitor (., ament_python).
# colcon stops descending at the first package.xml it finds, hence the two base paths.
build:
  base-paths: [".", "msg"]
test:
  base-paths: [".", "msg"]
list:
  base-paths: [".", "msg"]
graph:
  base-paths: [".", "msg"]
