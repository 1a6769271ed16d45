# Every program in the documentation is a test, so the docs cannot rot. At configure time each
# fenced ```cpp block of README.md and docs/*.md that contains `int main` is written to
# <build>/tests/docs/<page>_<n>.cpp (with a #line directive, so that compiler errors point at
# the page), built against amppi::core (and amppi::bullet when it includes amppi/bullet/) with
# the project's warnings, and run as the ctest docs_<page>_<n>, which must exit 0. Blocks
# without main are fragments and are not compiled. Editing a page re-runs the extraction.
set(fence "```")
set(pages ${PROJECT_SOURCE_DIR}/README.md)
file(GLOB doc_pages CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
list(APPEND pages ${doc_pages})

set(programs 0)
foreach(page IN LISTS pages)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${page})
  file(READ ${page} rest)
  get_filename_component(stem ${page} NAME_WE)
  string(TOLOWER "${stem}" stem)
  file(RELATIVE_PATH page_name ${PROJECT_SOURCE_DIR} ${page})
  set(line 1)  # line of `rest`'s first character in the page
  set(n 0)
  while(TRUE)
    string(FIND "${rest}" "${fence}cpp\n" begin)
    if(begin EQUAL -1)
      break()
    endif()
    # Skip to the block's first line, counting the lines skipped.
    math(EXPR skip "${begin} + 7")
    string(SUBSTRING "${rest}" 0 ${skip} before)
    string(REGEX MATCHALL "\n" newlines "${before}")
    list(LENGTH newlines count)
    math(EXPR line "${line} + ${count}")
    string(SUBSTRING "${rest}" ${skip} -1 rest)
    string(FIND "${rest}" "\n${fence}" end)
    if(end EQUAL -1)
      message(FATAL_ERROR "${page_name}:${line}: a ```cpp block is not closed")
    endif()
    math(EXPR end "${end} + 1")
    string(SUBSTRING "${rest}" 0 ${end} block)
    string(SUBSTRING "${rest}" ${end} -1 rest)
    set(block_line ${line})
    string(REGEX MATCHALL "\n" newlines "${block}")
    list(LENGTH newlines count)
    math(EXPR line "${line} + ${count}")

    string(REGEX MATCH "int[ \t]+main[ \t]*\\(" has_main "${block}")
    if(NOT has_main)
      continue()
    endif()
    math(EXPR n "${n} + 1")
    set(name docs_${stem}_${n})
    string(REGEX MATCH "#[ \t]*include[ \t]*[<\"]amppi/bullet/" needs_bullet "${block}")
    if(needs_bullet AND NOT TARGET amppi::bullet)
      amppi_missing_test_dependency(TESTS "${name} (${page_name}:${block_line})"
                                    NEEDS "amppi::bullet (libbullet-dev)")
      continue()
    endif()
    set(source ${CMAKE_CURRENT_BINARY_DIR}/${name}.cpp)
    file(WRITE ${source}.new "#line ${block_line} \"${page}\"\n${block}")
    file(COPY_FILE ${source}.new ${source} ONLY_IF_DIFFERENT)
    file(REMOVE ${source}.new)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE amppi::core amppi_project_warnings)
    if(needs_bullet)
      target_link_libraries(${name} PRIVATE amppi::bullet)
    endif()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 60 LABELS docs)
    math(EXPR programs "${programs} + 1")
  endwhile()
endforeach()
message(STATUS "amppi: ${programs} programs from the docs are tests (label docs)")

# The API reference builds without warnings (opt-in until every public symbol is documented).
if(AMPPI_DOCS_WARNINGS_AS_ERRORS AND NOT TARGET amppi_docs)
  amppi_missing_test_dependency(TESTS "docs_api_reference" NEEDS "Doxygen (doxygen)")
endif()
if(TARGET amppi_docs AND AMPPI_DOCS_WARNINGS_AS_ERRORS)
  add_test(NAME docs_api_reference
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target amppi_docs)
  set_tests_properties(docs_api_reference PROPERTIES TIMEOUT 300 LABELS docs)
endif()

# What the pages quote from the repository exists: file paths (README.md, docs/*.md, and the
# headers' comments), the configuration keys of docs/tuning.md (read by some example),
# tuning.md's row for every SolverConfig field, and no source line numbers. The script reads everything when it runs, so
# the test follows later edits of the pages and the sources without a re-configure.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME docs_quoted_references
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_references.py
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs_quoted_references PROPERTIES TIMEOUT 60 LABELS docs)
else()
  amppi_missing_test_dependency(TESTS "docs_quoted_references" NEEDS "Python 3 (python3)")
endif()
