from setuptools import find_packages, setup

package_name = 'boom_drivers'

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
        'Hardware drivers: the servo valve driver (limits, modes, watchdog) with loopback '
        'and CAN backends, the height sensor and cylinder sensor drivers, CAN framing.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'valve_driver = boom_drivers.valve_driver_node:main',
            'height_sensor = boom_drivers.height_sensor_node:main',
            'cylinder_sensor = boom_drivers.cylinder_sensor_node:main',
        ],
    },
)
