<?xml version="1.0"?>
<package format="2">
  <name>pbd_drake_models</name>
  <version>0.1.0</version>
  <description>Models of the pbd_drake spindle-assembly task (generated from spindle_task.yaml).</description>
  <maintainer email="pbd_drake@localhost">pbd_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
