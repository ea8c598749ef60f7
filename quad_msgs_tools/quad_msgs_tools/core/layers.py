"""The control layers the executive switches on and off (the paper's Moore automaton): one
definition of their names, shared by the topic names ('<layer>/enable', '<layer>/state',
quad_msgs_tools.topics) and the automaton's layer enables (quad_navigation.core.executive).

Pure Python; never imports ROS.
"""
#: angle (layer 1), height (2), position (3), navigation (4) and the open-loop looping maneuver
LAYERS = ('angle', 'height', 'position', 'navigation', 'looping')

__all__ = ['LAYERS']
