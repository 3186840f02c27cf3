# Warning and sanitizer flags applied to every proxguard target through proxguard_setup_target().
function(proxguard_setup_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                         -Wold-style-cast -Wcast-align -Wnull-dereference -Wdouble-promotion
                         -Wformat=2 -Wimplicit-fallthrough)
  if(PROXGUARD_STRICT)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

if(PROXGUARD_SANITIZE)
  if(NOT PROXGUARD_SANITIZE MATCHES "^(address,undefined|address|undefined|thread)$")
    message(FATAL_ERROR "PROXGUARD_SANITIZE='${PROXGUARD_SANITIZE}': must be address,undefined or thread")
  endif()
  add_compile_options(-fsanitize=${PROXGUARD_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PROXGUARD_SANITIZE})
endif()
