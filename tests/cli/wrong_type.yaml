beam:
  particles: seventy-four
