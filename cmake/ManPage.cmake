# Build step: the manual page of one program, by help2man from its --help and --version, with a
# COMMANDS section holding the --help of each subcommand (and of their subcommands), gzipped.
#   cmake -DPROGRAM=<exe> -DNAME=<name> -DSECTION=<1|8> -DDESCRIPTION=<text> -DSEE_ALSO=<text>
#         -DHELP2MAN=<help2man> -DGZIP=<gzip> -DOUT=<page.gz> -P ManPage.cmake
# Subcommands are the names listed under "Subcommands:" in CLI11's help text.

# The --help text of `PROGRAM ARGN...`, in `var`.
function(help_of var)
  execute_process(COMMAND "${PROGRAM}" ${ARGN} --help OUTPUT_VARIABLE text RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(JOIN " " cmd ${NAME} ${ARGN})
    message(FATAL_ERROR "${cmd} --help exited ${rc}: ${err}")
  endif()
  set(${var} "${text}" PARENT_SCOPE)
endfunction()

# The subcommand names listed in the help text `text`, in `var`.
function(subcommands_of var text)
  set(names)
  string(FIND "${text}" "\nSubcommands:\n" at)
  if(at GREATER_EQUAL 0)
    string(SUBSTRING "${text}" ${at} -1 block)
    string(SUBSTRING "${block}" 13 -1 block)  # after "\nSubcommands:"
    string(FIND "${block}" "\n\n" end)
    if(end GREATER_EQUAL 0)
      string(SUBSTRING "${block}" 0 ${end} block)
    endif()
    string(REGEX MATCHALL "\n  [a-z][a-z0-9_-]*" lines "${block}")
    foreach(l IN LISTS lines)
      string(STRIP "${l}" l)
      list(APPEND names ${l})
    endforeach()
  endif()
  set(${var} ${names} PARENT_SCOPE)
endfunction()

# `text` as roff for a no-fill block: backslashes and minus signs escaped, a leading . or ' made
# literal.
function(roff var text)
  string(REGEX REPLACE "[ \n]+$" "" text "${text}")
  string(REPLACE "\\" "\\e" text "${text}")
  string(REPLACE "-" "\\-" text "${text}")
  string(REGEX REPLACE "(^|\n)([.'])" "\\1\\\\&\\2" text "${text}")
  set(${var} "${text}" PARENT_SCOPE)
endfunction()

help_of(top)
subcommands_of(subs "${top}")
set(include "")
if(subs)
  string(APPEND include "[COMMANDS]\n")
  foreach(sub IN LISTS subs)
    help_of(text ${sub})
    roff(text "${text}")
    string(APPEND include ".SS \"${NAME} ${sub}\"\n.nf\n${text}\n.fi\n")
    subcommands_of(subsubs "${text}")
    foreach(subsub IN LISTS subsubs)
      help_of(text ${sub} ${subsub})
      roff(text "${text}")
      string(APPEND include ".SS \"${NAME} ${sub} ${subsub}\"\n.nf\n${text}\n.fi\n")
    endforeach()
  endforeach()
endif()
if(SEE_ALSO)
  string(REGEX REPLACE "([a-z-]+)\\(([0-9])\\)" "\\\\fB\\1\\\\fR(\\2)" refs "${SEE_ALSO}")
  string(REPLACE "-" "\\-" refs "${refs}")
  string(APPEND include "[SEE ALSO]\n${refs}\n")
endif()

get_filename_component(dir "${OUT}" DIRECTORY)
file(MAKE_DIRECTORY "${dir}")
set(tmp "${OUT}.tmp")
file(WRITE "${tmp}.h2m" "${include}")
execute_process(COMMAND "${HELP2MAN}" --no-info --section=${SECTION} --name=${DESCRIPTION}
                        --include=${tmp}.h2m --output=${tmp} "${PROGRAM}"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "help2man ${NAME} failed (${rc}): ${err}")
endif()
execute_process(COMMAND "${GZIP}" -9nc "${tmp}" OUTPUT_FILE "${tmp}.gz" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "gzip ${tmp} failed (${rc})")
endif()
file(RENAME "${tmp}.gz" "${OUT}")
file(REMOVE "${tmp}" "${tmp}.h2m")
