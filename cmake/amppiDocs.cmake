# The API reference: `cmake --build <build> --target amppi_docs` runs Doxygen over include/amppi
# and the pages of docs/, writes HTML to <build>/docs/html and the warnings to
# <build>/docs/warnings.log, then prints how many warnings there were. The target exists only
# when Doxygen is found (Debian: apt-get install doxygen). With AMPPI_DOCS_WARNINGS_AS_ERRORS the
# target fails on any warning, e.g. a public symbol without a doc comment.
#
# Run as a script (cmake -DLOG=... -DIMAGES=... -DHTML=... [-DSTRICT=ON] -P amppiDocs.cmake) it
# copies the README's images next to the HTML and reports the warnings.
if(CMAKE_SCRIPT_MODE_FILE)
  if(EXISTS "${IMAGES}")
    file(COPY "${IMAGES}/" DESTINATION "${HTML}/docs/images")  # README.md links docs/images/
  endif()
  set(count 0)
  if(EXISTS "${LOG}")
    file(STRINGS "${LOG}" lines REGEX "warning:")
    list(LENGTH lines count)
  endif()
  if(count GREATER 0)
    file(READ "${LOG}" text)
    message("${text}")
  endif()
  message(STATUS "amppi_docs: ${count} Doxygen warnings (${LOG})")
  if(STRICT AND count GREATER 0)
    message(FATAL_ERROR "amppi_docs: warnings are errors (AMPPI_DOCS_WARNINGS_AS_ERRORS)")
  endif()
  return()
endif()

include_guard(GLOBAL)
option(AMPPI_BUILD_DOCS "Provide the amppi_docs target (needs Doxygen)" ${PROJECT_IS_TOP_LEVEL})
option(AMPPI_DOCS_WARNINGS_AS_ERRORS "amppi_docs fails on any Doxygen warning" OFF)
if(NOT AMPPI_BUILD_DOCS)
  return()
endif()
find_package(Doxygen QUIET)
if(NOT DOXYGEN_FOUND)
  message(STATUS "amppi: Doxygen not found; no amppi_docs target")
  return()
endif()

set(AMPPI_DOCS_OUTPUT ${PROJECT_BINARY_DIR}/docs)
# The guides become pages of the reference, README.md its main page.
file(GLOB amppi_docs_pages CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md
     ${PROJECT_SOURCE_DIR}/docs/*.dox)
set(AMPPI_DOCS_MAINPAGE ${PROJECT_SOURCE_DIR}/README.md)
list(PREPEND amppi_docs_pages ${AMPPI_DOCS_MAINPAGE})
list(JOIN amppi_docs_pages " " AMPPI_DOCS_PAGES)
set(AMPPI_DOCS_IMAGE_PATH "")
if(EXISTS ${PROJECT_SOURCE_DIR}/docs/images)
  set(AMPPI_DOCS_IMAGE_PATH ${PROJECT_SOURCE_DIR}/docs/images)
endif()
configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${AMPPI_DOCS_OUTPUT}/Doxyfile @ONLY)

add_custom_target(amppi_docs
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${AMPPI_DOCS_OUTPUT}/html ${AMPPI_DOCS_OUTPUT}/warnings.log
  COMMAND Doxygen::doxygen ${AMPPI_DOCS_OUTPUT}/Doxyfile
  COMMAND ${CMAKE_COMMAND} -DLOG=${AMPPI_DOCS_OUTPUT}/warnings.log
          -DIMAGES=${PROJECT_SOURCE_DIR}/docs/images -DHTML=${AMPPI_DOCS_OUTPUT}/html
          -DSTRICT=${AMPPI_DOCS_WARNINGS_AS_ERRORS} -P ${CMAKE_CURRENT_LIST_FILE}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  COMMENT "amppi: API reference in ${AMPPI_DOCS_OUTPUT}/html"
  VERBATIM)
