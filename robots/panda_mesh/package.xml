<?xml version="1.0"?>
<package format="2">
  <name>panda_mesh_description</name>
  <version>0.1.0</version>
  <description>A Panda description with mesh colliders, written for safehri's tests (robots/gen_panda_mesh.py).</description>
  <maintainer email="safehri@example.org">safehri</maintainer>
  <license>Apache-2.0</license>
</package>
