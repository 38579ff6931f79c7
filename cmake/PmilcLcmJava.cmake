# pmilc_lcm_java(<target> JAR <path> LCM_FILES <file.lcm>…): one jar of the given LCM types for
# the Java side of LCM (lcm-spy decodes and plots every field with it on its class path;
# lcm.logging.Log reads a log with it). lcm-gen --java, javac against the lcm.jar of the lcm
# Python wheel (<lcm_DIR>/../../../share/java/lcm.jar), jar. Part of ALL; where no JDK (javac and
# jar) or no lcm.jar is found, one STATUS line says so and nothing is built.
include_guard(GLOBAL)

function(pmilc_lcm_java target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "JAR" "LCM_FILES")
  get_filename_component(lcm_jar "${lcm_DIR}/../../../share/java/lcm.jar" ABSOLUTE)
  find_package(Java 1.8 QUIET COMPONENTS Development)
  if(NOT Java_JAVAC_EXECUTABLE OR NOT Java_JAR_EXECUTABLE)
    unset(Java_JAVAC_EXECUTABLE CACHE)  # looked for again at the next cmake run (a JDK installed later)
    unset(Java_JAR_EXECUTABLE CACHE)
    unset(Java_JAVA_EXECUTABLE CACHE)
    message(STATUS "lcm java: no JDK (javac, jar) found: the jar of the LCM types for lcm-spy is not built "
                   "(Debian: apt-get install default-jdk-headless)")
    return()
  endif()
  if(NOT EXISTS "${lcm_jar}")
    message(STATUS "lcm java: ${lcm_jar} not found: the jar of the LCM types for lcm-spy is not built")
    return()
  endif()
  set(work ${CMAKE_BINARY_DIR}/java)
  add_custom_command(
    OUTPUT ${arg_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${work}/src ${work}/classes
    COMMAND ${CMAKE_COMMAND} -E make_directory ${work}/src ${work}/classes
    COMMAND lcm-gen --java --jpath ${work}/src ${arg_LCM_FILES}
    COMMAND ${CMAKE_COMMAND} -DJAVAC=${Java_JAVAC_EXECUTABLE} -DCP=${lcm_jar} -DSRC=${work}/src -DOUT=${work}/classes
            -P ${PROJECT_SOURCE_DIR}/cmake/PmilcJavac.cmake
    COMMAND ${Java_JAR_EXECUTABLE} cf ${arg_JAR} -C ${work}/classes .
    DEPENDS ${arg_LCM_FILES} lcm-gen ${PROJECT_SOURCE_DIR}/cmake/PmilcJavac.cmake
    COMMENT "lcm-gen --java + javac + jar: ${arg_JAR}"
    VERBATIM)
  add_custom_target(${target} ALL DEPENDS ${arg_JAR})
  set(PMILC_LCM_JAR ${arg_JAR} CACHE INTERNAL "The jar of every pmilc LCM type (lcm-spy's CLASSPATH)")
  set(PMILC_LCM_CORE_JAR ${lcm_jar} CACHE INTERNAL "lcm.jar of the lcm wheel")
  set(PMILC_JAVA ${Java_JAVA_EXECUTABLE} CACHE INTERNAL "java")
  set(PMILC_JAVAC ${Java_JAVAC_EXECUTABLE} CACHE INTERNAL "javac")
endfunction()
