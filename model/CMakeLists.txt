# The robot's one model description and its leg kinematics. Pure C++: no Bullet, no DDS,
# so the physics server and the leg controllers share exactly the same numbers.
hannibal_add_library(model
  SOURCES src/robot_model.cpp src/kinematics.cpp src/node.cpp src/bus_frame.cpp)
