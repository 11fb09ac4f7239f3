# bullet_fetch.so: FetchReach, FetchPush, FetchSlide, FetchPickAndPlace on Bullet's btMultiBody.
find_package(Bullet REQUIRED)  # CMake's FindBullet: BULLET_INCLUDE_DIRS, BULLET_LIBRARIES (Debian libbullet-dev)

aacher_add_plugin(bullet_fetch bullet_fetch.cpp arm.cpp scene_layout.cpp scene_world.cpp)
target_include_directories(bullet_fetch SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(bullet_fetch PRIVATE aacher::robots ${BULLET_LIBRARIES} Eigen3::Eigen)
