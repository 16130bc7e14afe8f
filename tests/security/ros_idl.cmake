# cmake -DIN="a.idl;b.idl" -DOUT=x.idl -P ros_idl.cmake
# Writes the project's IDL as fastddsgen -typeros2 names it, for another
# vendor's code generator: one file (includes inlined), the types inside
# module dds_ and every struct renamed <Name>_ (semvs::msg::dds_::StageState_).
set(text "")
foreach(f ${IN})
  file(READ ${f} part)
  string(REGEX REPLACE "#include \"[A-Za-z]+\\.idl\"\n" "" part "${part}")
  string(APPEND text "${part}\n")
endforeach()
string(REPLACE "module semvs { module msg {" "module semvs { module msg { module dds_ {" text "${text}")
string(REPLACE "}; };" "}; }; };" text "${text}")
string(REGEX MATCHALL "struct [A-Za-z0-9_]+" decls "${text}")
foreach(d ${decls})
  string(REPLACE "struct " "" name "${d}")
  # twice: a name can follow another renamed one with a single separator
  foreach(pass 1 2)
    string(REGEX REPLACE "([^A-Za-z0-9_])${name}([^A-Za-z0-9_])" "\\1${name}_\\2" text "${text}")
  endforeach()
endforeach()
file(WRITE ${OUT} "${text}")
