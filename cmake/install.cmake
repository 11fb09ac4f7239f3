# `cmake --install build --prefix P` and `cpack -G DEB`: the installed tree, in the GNU layout under P.
#   bin/aacher, bin/aubo_emulator
#   lib/aacher/plugins/*.so          the plugins, found by the host from its own file
#   lib/aacher/libaacher_mpi.so      dlopened by the host under mpirun
#   share/aacher/robots, configs     found by the plugins (robots) and `aacher sweep` (configs) from their files
#   lib/python3/dist-packages/aacher the Python package (framework/python)
#   include/aacher, lib/cmake/AacherSDK, share/doc/aacher/sdk/ABI.md   the SDK (component sdk, sdk/)
#   share/doc/aacher                 README.md and the docs, at their paths in the repository (links work)
# The host installs itself (framework/); the rest is here so that no folder's CMakeLists needs to know the layout.

foreach(t agent_ddpg_her agent_aacher bullet_fetch simbody_aubo aubo_bridge)
  if(TARGET ${t})
    install(TARGETS ${t} LIBRARY DESTINATION ${AACHER_INSTALL_PLUGINDIR} COMPONENT runtime)
  endif()
endforeach()
# plugins/ holds projects of their own (ExternalProject): their files.
foreach(p pointmass mujoco_fetch)
  if(TARGET plugin_${p})
    install(FILES ${AACHER_PLUGIN_DIR}/${p}.so DESTINATION ${AACHER_INSTALL_PLUGINDIR} COMPONENT runtime)
  endif()
endforeach()
if(TARGET aacher_mpi)
  install(TARGETS aacher_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/aacher COMPONENT runtime)
endif()
if(TARGET aubo_emulator)
  install(TARGETS aubo_emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
endif()

# The descriptions without their generators (robots/fetch/generate.py, robots/aubo_i5/make_meshes.py).
install(DIRECTORY robots/fetch robots/aubo_i5 DESTINATION ${AACHER_INSTALL_DATADIR}/robots COMPONENT runtime
        FILES_MATCHING PATTERN "*.urdf" PATTERN "*.stl" PATTERN "*.obj")
install(DIRECTORY configs/ DESTINATION ${AACHER_INSTALL_DATADIR}/configs COMPONENT runtime)

install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs COMPONENT runtime PATTERN runs EXCLUDE)
foreach(readme agents/README.md robots/README.md environments/aubo/README.md environments/aubo_bridge/README.md
               environments/bullet_fetch/README.md environments/simbody_aubo/README.md
               plugins/mujoco_fetch/README.md tests/fuzz/README.md)
  get_filename_component(dir ${readme} DIRECTORY)
  install(FILES ${readme} DESTINATION ${CMAKE_INSTALL_DOCDIR}/${dir} COMPONENT runtime)
endforeach()

# The .deb: everything above in one package for /usr. Depends: the Debian packages of the libraries the files link
# (dpkg-shlibdeps, which needs `file`), and the Python and NumPy the module was built for. The binaries are built
# for this machine's CPU unless configured with -DAACHER_NATIVE=OFF.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME aacher)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "AACHER developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "goal-conditioned robot RL: AACHER and DDPG+HER, Fetch tasks in Bullet, the AUBO-i5 in Simbody")
set(CPACK_PACKAGE_DESCRIPTION
    "The aacher host, its agent and env plugins behind a C ABI, their robot descriptions and configs, the plugin SDK and the Python module.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
if(TARGET aacher_python)
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "${AACHER_PYTHON_DEB_DEPENDS}")
endif()
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "ffmpeg, gnuplot-nox, openmpi-bin, cmake, g++")
include(CPack)
