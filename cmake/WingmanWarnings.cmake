# wingman_warnings(<target>): the project's warning set, applied to our own targets only.
function(wingman_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local
                                           -Wnon-virtual-dtor -Wno-unused-parameter)
endfunction()
