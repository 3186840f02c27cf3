# Layered OBJECT libraries whose includes the compiler enforces.
#
# proxguard_stage_layer(STAGE HEADER_ROOT LAYER ALLOWED...): make the folder STAGE hold one link
# per name in LAYER and ALLOWED to HEADER_ROOT/<name>, and nothing else. Code compiled with STAGE's
# parent folder (lib) or STAGE itself (daemon) as include path finds the headers of its own layer
# and of the layers below it; an include of any other layer's header fails with "No such file".
function(proxguard_stage_layer stage header_root layer)
  file(REMOVE_RECURSE ${stage})
  file(MAKE_DIRECTORY ${stage})
  foreach(allowed ${layer} ${ARGN})
    if(NOT IS_DIRECTORY ${header_root}/${allowed})
      message(FATAL_ERROR "layer '${layer}': no header folder ${header_root}/${allowed}")
    endif()
    file(CREATE_LINK ${header_root}/${allowed} ${stage}/${allowed} SYMBOLIC)
  endforeach()
endfunction()
