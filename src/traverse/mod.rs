//! Ray traversals of the octree, behind one interface.
