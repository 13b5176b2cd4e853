hannibal_add_test(test_model
  SOURCES test_robot_model.cpp test_kinematics.cpp test_node.cpp
  DEPS hannibal::model
  LABELS model)
