# Embeds every file of web/dist in posemap_app as a generated C++ source
# (web_assets_embed.cmake writes byte arrays; no xxd needed).  When web/dist is
# absent the table is empty and the server says how to build the front end.
set(POSEMAP_WEB_DIST ${PROJECT_SOURCE_DIR}/web/dist)
set(POSEMAP_WEB_FILES)
if(POSEMAP_WEB)
  file(GLOB_RECURSE POSEMAP_WEB_FILES CONFIGURE_DEPENDS ${POSEMAP_WEB_DIST}/*)
endif()
set(POSEMAP_WEB_CPP ${CMAKE_CURRENT_BINARY_DIR}/web_assets_data.cpp)
add_custom_command(
  OUTPUT ${POSEMAP_WEB_CPP}
  COMMAND ${CMAKE_COMMAND} -DDIST=${POSEMAP_WEB_DIST} "-DFILES=${POSEMAP_WEB_FILES}"
          -DOUT=${POSEMAP_WEB_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/web_assets_embed.cmake
  DEPENDS ${POSEMAP_WEB_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/web_assets_embed.cmake
  COMMENT "Embedding the studio front end (${POSEMAP_WEB_DIST})"
  VERBATIM)
target_sources(posemap_app PRIVATE ${POSEMAP_WEB_CPP})
