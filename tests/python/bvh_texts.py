"""Small BVH texts shared by the BVH tests."""

# A root with 6 channels, a joint ending in an End Site, and a leaf JOINT without one; two frames.
SMALL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Leg
\t{
\t\tOFFSET 1 -2 0.5
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -3 0
\t\t}
\t}
\tJOINT Tail
\t{
\t\tOFFSET 0 0 -1
\t\tCHANNELS 3 Yrotation Zrotation Xrotation
\t}
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 10 20 30 1 2 3 4 5 6
-1 -2 -3 -10 -20 -30 -1 -2 -3 -4 -5 -6
"""
