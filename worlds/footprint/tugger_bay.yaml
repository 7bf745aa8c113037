# A 1.2 x 0.6 m tugger (rear-axle reference point) leaves a 1.6 m aisle between two shelf rows
# and backs into a 1.2 m bay. The disc that circumscribes its footprint (radius 1.04 m) fits
# neither; the footprint does, so hybridplan plans it with regions that know the heading.
name: tugger_bay
bounds: [0, 0, 22, 12]
obstacles:
  - [[4, 7.8], [13, 7.8], [13, 12], [4, 12]]      # shelf row above the aisle
  - [[4, 4.6], [13, 4.6], [13, 6.2], [4, 6.2]]    # shelf row below the aisle
  - [[15.0, 0], [17.0, 0], [17.0, 2.2], [15.0, 2.2]]  # left side of the bay
  - [[18.2, 0], [20.2, 0], [20.2, 2.2], [18.2, 2.2]]  # right side of the bay
start: [2.0, 7.0, 0.0]
goal: [17.6, 0.45, 1.5707963]          # backed in: the body faces out of the bay (+y)
robot:
  footprint: [[-0.2, -0.3], [1.0, -0.3], [1.0, 0.3], [-0.2, 0.3]]
  wheelbase: 0.8
  max_steering_deg: 40
safety_margin: 0.1
