/**
 * The ground plane of a skeleton and a rigid placement on it, shared by the crowd's placement,
 * its renderer, its export and seamless loops.
 *
 * Ground coordinates (a, b): the two horizontal file axes, ordered so that a heading of theta
 * radians turns (a, b) counter-clockwise, a' = cos a - sin b, b' = sin a + cos b, which is
 * exactly axis_angle_matrix(up, theta): (a, b) = (Z, X) for a Y-up skeleton, (X, Y) for a Z-up
 * one. File units throughout.
 */

/** File axis indices [a, b] of the ground plane for up axis 1 (Y) or 2 (Z). */
export function groundIndices(up: 1 | 2): [number, number] {
  return up === 1 ? [2, 0] : [0, 1];
}

/** A rigid placement on the ground: the motion's frame-0 origin goes to (a, b), turned by heading. */
export interface Placement {
  a: number;
  b: number;
  /** Radians about the up axis, counter-clockwise in (a, b). */
  heading: number;
}
