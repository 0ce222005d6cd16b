from setuptools import find_packages, setup

package_name = 'boom_arc_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Boom roll-control maintainers',
    maintainer_email='maintainers@example.com',
    description=(
        'Setpoint generator (roll to a C3 cylinder trajectory), the adaptive robust '
        "controller, the paper's PI and passive, the input guards and the command mux; "
        'their nodes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'setpoint = boom_arc_controller.setpoint_node:main',
            'controller = boom_arc_controller.controller_node:main',
            'command_mux = boom_arc_controller.command_mux_node:main',
        ],
    },
)
