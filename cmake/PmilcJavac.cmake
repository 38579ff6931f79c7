# cmake -DJAVAC=… -DCP=… -DSRC=dir -DOUT=dir -P PmilcJavac.cmake: javac every .java under SRC
# (the file list is only known after lcm-gen ran, hence a script).
file(GLOB_RECURSE sources "${SRC}/*.java")
if(NOT sources)
  message(FATAL_ERROR "javac: no .java files under ${SRC}")
endif()
execute_process(COMMAND ${JAVAC} -nowarn -source 8 -target 8 -Xlint:-options -cp ${CP} -d ${OUT} ${sources}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "javac failed (${rc})")
endif()
