# The peer of bench_pipeline: the `maghead heading` computation as a plain awk script (awk -F, with atan2, sin,
# cos). Input: t_s,mx,my,mz,ax,ay,az with a header. Variables (-v): the folded calibration+axes matrix a11..a33,
# the hard iron b1..b3, the axis matrix c11..c33 for the accelerometer, decl (deg), and the thresholds.
# Same steps as HeadingPipeline: calibrate and map axes, level, tilt-compensate, declination, field norm and dip,
# flags norm/dip/tilt/weak_h/stale against running references (warm-up mean, then bounded steps).
BEGIN {
  OFS = ","; d2r = atan2(0, -1) / 180; r2d = 180 / atan2(0, -1)
  print "t_s,roll_deg,pitch_deg,magnetic_heading_deg,true_heading_deg,declination_deg,horizontal_field,field_norm,dip_deg,flags"
}
NR == 1 { next }
{
  if (NF != 7) { print $1, "", "", "", "", "", "", "", "", "bad_row"; havep = 0; next }
  u1 = $2 - b1; u2 = $3 - b2; u3 = $4 - b3
  mx = a11 * u1 + a12 * u2 + a13 * u3; my = a21 * u1 + a22 * u2 + a23 * u3; mz = a31 * u1 + a32 * u2 + a33 * u3
  fx = c11 * $5 + c12 * $6 + c13 * $7; fy = c21 * $5 + c22 * $6 + c23 * $7; fz = c31 * $5 + c32 * $6 + c33 * $7
  roll = atan2(-fy, -fz); pitch = atan2(fx, sqrt(fy * fy + fz * fz))
  sr = sin(roll); cr = cos(roll); sp = sin(pitch); cp = cos(pitch)
  y = -my * cr + mz * sr; x = mx * cp + (my * sr + mz * cr) * sp; v = -mx * sp + (my * sr + mz * cr) * cp
  h = sqrt(x * x + y * y); n = sqrt(mx * mx + my * my + mz * mz); fn = sqrt(fx * fx + fy * fy + fz * fz)
  psi = atan2(y, x) * r2d; if (psi < 0) psi += 360
  tru = psi + decl; if (tru >= 360) tru -= 360; if (tru < 0) tru += 360
  dip = atan2(v, h)
  if (k == 0) { fref = n; dref = dip }
  flags = ""
  nok = (n - fref <= ntol * fref && fref - n <= ntol * fref); dok = (dip - dref <= dtol && dref - dip <= dtol)
  stale = (havep && $2 == p2 && $3 == p3 && $4 == p4)
  if (!nok) flags = "norm"
  if (!dok) flags = flags (flags == "" ? "" : "|") "dip"
  if (fn - g > ttol * g || g - fn > ttol * g) flags = flags (flags == "" ? "" : "|") "tilt"
  if (h < wtol * fref) flags = flags (flags == "" ? "" : "|") "weak_h"
  if (stale) flags = flags (flags == "" ? "" : "|") "stale"
  if (!stale) {
    if (k < warm) { k++; fref += (n - fref) / k; dref += (dip - dref) / k }
    else {
      if (nok) fref += (n > fref ? rate * fref : (n < fref ? -rate * fref : 0))
      if (dok) dref += (dip > dref ? rate : (dip < dref ? -rate : 0))
    }
  }
  p2 = $2; p3 = $3; p4 = $4; havep = 1
  printf "%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s\n", $1, roll * r2d, pitch * r2d, psi, tru, decl, h, n, dip * r2d, flags
}
