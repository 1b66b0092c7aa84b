// The lecture's "old" vertex shader: positions are already in NDC.
in vec4 vPosition;

void main () {
    // The value of vPosition should be between -1.0 and +1.0
    gl_Position = vPosition;
}
