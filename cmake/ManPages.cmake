# Manual pages of the four programs, generated at build time by help2man from each program's
# --help and --version (and the --help of every subcommand, cmake/ManPage.cmake), gzipped
# (gzip -9n) into <build>/man/man<section>/ (a MANPATH folder) and installed to share/man/man1
# (man8 for the daemon) with the programs. tests/cli/man_pages.sh checks them. Not in sanitizer builds (their programs are
# not packaged, and running them at build time needs the sanitizer's runtime set-up).
if(PROXGUARD_SANITIZE)
  set(PROXGUARD_MAN_PAGES_DEFAULT OFF)
else()
  set(PROXGUARD_MAN_PAGES_DEFAULT ON)
endif()
option(PROXGUARD_MAN_PAGES "Generate the manual pages with help2man" ${PROXGUARD_MAN_PAGES_DEFAULT})
if(NOT PROXGUARD_MAN_PAGES)
  return()
endif()
find_program(PROXGUARD_HELP2MAN help2man)
if(NOT PROXGUARD_HELP2MAN)
  message(WARNING "help2man not found: no manual pages (tools/install-deps installs it; "
                  "-DPROXGUARD_MAN_PAGES=OFF silences this)")
  return()
endif()

# target;section;NAME-section description
set(PROXGUARD_MAN_proxguardd 8 "proxguard real-time collision avoidance daemon for a robot arm")
set(PROXGUARD_MAN_proxguard 1 "proxguard offline tool: kinematics, classification, simulation, calibration")
set(PROXGUARD_MAN_proxguardctl 1 "status and control client of the proxguardd daemon")
set(PROXGUARD_MAN_proxguard-pxi-sim 1 "simulator of the NI PXI side of the proxguard link")

set(PROXGUARD_MAN_PROGRAMS)
foreach(prog proxguardd proxguard proxguardctl proxguard-pxi-sim)
  if(TARGET ${prog})
    list(GET PROXGUARD_MAN_${prog} 0 section)
    list(APPEND PROXGUARD_MAN_PROGRAMS ${prog})
    list(APPEND PROXGUARD_MAN_REFS "${prog}(${section})")
  endif()
endforeach()
set(PROXGUARD_MAN_OUTPUTS)
foreach(prog IN LISTS PROXGUARD_MAN_PROGRAMS)
  list(GET PROXGUARD_MAN_${prog} 0 section)
  list(GET PROXGUARD_MAN_${prog} 1 description)
  set(see_also ${PROXGUARD_MAN_REFS})
  list(REMOVE_ITEM see_also "${prog}(${section})")
  list(JOIN see_also ", " see_also)
  set(out ${PROJECT_BINARY_DIR}/man/man${section}/${prog}.${section}.gz)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:${prog}> -DNAME=${prog} -DSECTION=${section}
            "-DDESCRIPTION=${description}" "-DSEE_ALSO=${see_also}" -DHELP2MAN=${PROXGUARD_HELP2MAN}
            -DGZIP=${PROXGUARD_GZIP} -DOUT=${out} -P ${PROJECT_SOURCE_DIR}/cmake/ManPage.cmake
    DEPENDS ${prog} ${PROJECT_SOURCE_DIR}/cmake/ManPage.cmake
    COMMENT "help2man ${prog}.${section}" VERBATIM)
  install(FILES ${out} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section} COMPONENT programs)
  list(APPEND PROXGUARD_MAN_OUTPUTS ${out})
endforeach()
add_custom_target(proxguard_man_pages ALL DEPENDS ${PROXGUARD_MAN_OUTPUTS})
