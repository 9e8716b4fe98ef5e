# Compiler flags shared by every telemill target.

add_library(telemill_options INTERFACE)
add_library(telemill::options ALIAS telemill_options)

target_compile_options(telemill_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
  -Wdouble-promotion -Wimplicit-fallthrough)
if(TELEMILL_WERROR)
  target_compile_options(telemill_options INTERFACE -Werror)
endif()

if(TELEMILL_SANITIZE)
  # Applied globally so that gtest, generated DDS code and our code agree on
  # the instrumented runtime.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(TELEMILL_TSAN)
  if(TELEMILL_SANITIZE)
    message(FATAL_ERROR "TELEMILL_TSAN and TELEMILL_SANITIZE exclude each other (one sanitizer runtime per program)")
  endif()
  # Global for the same reason as ASan: a std::thread started in gtest or an
  # atomic in a header must be instrumented wherever it is compiled, or the
  # happens-before edges through it are invisible and reported as races.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(TELEMILL_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TELEMILL_FUZZ needs clang (libFuzzer); configure with the 'asan' preset")
endif()

# Generated code (fastddsgen) is not ours to fix; compile it without our
# warning set but keep it out of -Werror.
function(telemill_relax_warnings target)
  target_compile_options(${target} PRIVATE -w)
endfunction()
