# common/core: pure model code (Eigen only, no DDS, no threads of its own).
# common/mesh: triangle-mesh stencils on FCL, behind core's Stencil interface.
# common/link: the DDS edge shared by both halves (the only code that sees DDS).
add_subdirectory(core)
add_subdirectory(mesh)
add_subdirectory(link)
