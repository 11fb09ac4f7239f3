# Robot descriptions, the URDF/mesh loader (urdfdom + assimp) and the software renderer of the model: the library
# `aacher_robots`. Knows no physics engine.
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_library(AACHER_TINYXML_LIBRARY tinyxml REQUIRED)  # urdfdom's XML parser; the loop check reads the file with it

add_library(aacher_robots STATIC src/urdf_loader.cpp src/mesh_loader.cpp src/model.cpp src/render.cpp src/data_dir.cpp)
add_library(aacher::robots ALIAS aacher_robots)
set_target_properties(aacher_robots PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(aacher_robots PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aacher_robots PUBLIC Eigen3::Eigen PRIVATE urdfdom::urdfdom_model assimp::assimp ${AACHER_TINYXML_LIBRARY})

# data_dir(): an installed tree's share/aacher found from a plugin's or program's own file, else (a build tree)
# the source tree.
target_compile_definitions(aacher_robots PRIVATE
  AACHER_INSTALL_PLUGINDIR="${AACHER_INSTALL_PLUGINDIR}"
  AACHER_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}"
  AACHER_INSTALL_DATADIR="${AACHER_INSTALL_DATADIR}"
  AACHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The descriptions in the source tree, for the tests.
set(AACHER_ROBOTS_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "robot descriptions folder")
