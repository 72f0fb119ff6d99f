# board/: facts about a box (GPIO line names, thread/CPU table, DDS profile, systemd and udev
# files). Data and constexpr tables only; see board/README.md.
add_library(nasion_board STATIC src/Boards.cpp)
target_include_directories(nasion_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(nasion_board PRIVATE ${NASION_WARNINGS})
add_library(nasion::board ALIAS nasion_board)
nasion_add_unit_test(board SOURCES test/BoardTest.cpp LIBS nasion::board)
