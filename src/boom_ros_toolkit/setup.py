from setuptools import find_packages, setup

package_name = 'boom_ros_toolkit'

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
        'The ROS 2 toolkit every node of the boom stack builds on: parameter schemas and '
        'their rclpy glue, the node runner, the in-process bus, live-view copies, QoS, '
        'clock and stamps, lifecycle and message helpers.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
