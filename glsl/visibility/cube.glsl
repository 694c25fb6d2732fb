bool cube_occluded(vec3 origin, vec3 w) { return false; }  // WIP
